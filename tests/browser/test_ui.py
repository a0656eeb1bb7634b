"""The browser UI in Debian's Chromium against a real `serve` on the emulated vehicle: the scene
draws, the pilot flies from the panes, observers only watch, and nothing leaves the machine."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

import cv2
import httpx
import numpy as np
import pytest
from playwright.sync_api import Page

from groundstation.adapters.recorder.check import verify
from groundstation.service.ui.editor import SELECTED_COLOUR, WAYPOINT_COLOUR
from groundstation.service.ui.panes.thermal import THERMAL_SCALE
from groundstation.service.ui.scene import FENCE_COLOUR, TRAIL_COLOUR
from tests.pages import (
    PAGE_S,
    chromium,
    colours,
    commands_as_the_state_allows,
    confirm,
    eventually,
    pixels_of,
    screenshot,
    tab,
)
from tests.stations import Pilot, served

# The element is inside the viewport and nothing covers its middle.
ON_TOP = """e => { const r = e.getBoundingClientRect();
    return r.top >= 0 && r.bottom <= innerHeight && document.elementFromPoint((r.left + r.right) / 2,
        (r.top + r.bottom) / 2) === e; }"""


def _state(api: Pilot) -> str:
    return str(api.status()["state"])


def _hottest_near_the_middle(page: Page) -> bool:
    """The thermal pane's image (inferno: the hottest pixel is the brightest) has its hottest pixel
    near its middle, where the camera looks straight down."""
    images = page.locator("img")
    thermal = [images.nth(i) for i in range(images.count())
               if images.nth(i).evaluate("e => e.naturalWidth") == 32 * THERMAL_SCALE]
    assert len(thermal) == 1, f"{len(thermal)} thermal images on the page"
    pixels = cv2.cvtColor(pixels_of(page, thermal[0]), cv2.COLOR_BGR2GRAY)
    h, w = pixels.shape
    y, x = np.unravel_index(int(np.argmax(cv2.GaussianBlur(pixels, (9, 9), 0))), pixels.shape)
    return abs(x - w / 2) < w / 5 and abs(y - h / 2) < h / 5 and int(pixels.max()) > 200


@pytest.mark.timeout(300)
def test_the_pilot_flies_from_the_page_and_stops_it(tmp_path) -> None:
    with served(tmp_path) as (url, _), chromium() as browser:
        api = Pilot(url, "watcher")  # takes the lease first: the page starts as an observer
        page = browser.page(url)
        shot = screenshot(page, "ui-start")
        assert shot.std() > 20 and colours(shot) > 500  # a drawn scene, not blank
        arm = page.get_by_role("button", name="Arm", exact=True)
        assert arm.is_disabled() and page.get_by_text("observing: watcher holds the lease").is_visible()
        page.get_by_role("button", name="Take control").click()
        eventually(lambda: not arm.is_disabled(), PAGE_S, "the controls enabled after taking the lease")
        eventually(lambda: page.get_by_text("you hold the lease").is_visible(), PAGE_S, "the lease said to be ours")
        api.wait_calibrated()
        commands_as_the_state_allows(page, api.status)
        arm.click()  # (a press alone asks: the slider confirms)
        eventually(lambda: page.get_by_text("Slide to arm").count() == 1, PAGE_S, "the confirmation asked")
        page.get_by_role("slider").press("End")  # the slider at its end at once, as a click there puts it
        eventually(lambda: page.get_by_text("a click at its end is not enough").count() == 1, PAGE_S, "a jump refused")
        assert _state(api) == "disarmed"
        page.get_by_role("button", name="Cancel").click()
        confirm(page, "Arm")
        eventually(lambda: _state(api) == "armed", PAGE_S, "armed from the page")
        commands_as_the_state_allows(page, api.status)
        battery = page.get_by_text(" mAh used").first
        before = battery.inner_text()
        plot_before = pixels_of(page, page.locator(".uplot").first)
        confirm(page, "Take off")
        eventually(lambda: _state(api) == "holding", PAGE_S, "taking off from the page")
        eventually(lambda: api.status()["position_m"][2] > 0.8, 30, "climbing")
        assert battery.inner_text() != before  # the battery drains in flight, and the pane says so
        assert not np.array_equal(pixels_of(page, page.locator(".uplot").first), plot_before)  # the altitude plot moves
        page.get_by_text("Inject (simulator)").click()
        page.get_by_role("button", name="Warm patch below (45 °C)").click()
        eventually(lambda: _hottest_near_the_middle(page), 10, "the warm patch under the vehicle in the thermal pane")
        assert [box["temp_c"] for box in api.status()["terrain"]] == [45.0]  # in the station's world, drawn
        page.get_by_text("Battery", exact=True).first.scroll_into_view_if_needed()
        screenshot(page, "ui-flying")  # the panes at the top of the panel, the warm patch below the vehicle
        commands_as_the_state_allows(page, api.status)  # in the air: no Arm, no Disarm (the EMERGENCY STOP cuts)
        page.get_by_role("button", name="Fail motor").click()
        t_fault = time.monotonic()
        alarm = page.get_by_text("ROTOR FAULT: motor 1")
        eventually(lambda: alarm.count() > 0, 10, "the rotor-fault alarm")
        assert time.monotonic() - t_fault <= 2.0  # detection (p90 0.6 s in campaign faults) plus the pane's refresh
        eventually(lambda: page.get_by_text("M1 FAILED").is_visible(), 2, "the failed motor in the Faults pane")
        assert page.get_by_text("beavis (acting)").count() == 1 and page.get_by_text("paper (shadow)").count() == 1
        eventually(lambda: any(line.startswith("beavis: CUSUM M1") and line.endswith("over")
                               for line in page.get_by_text("beavis: CUSUM M1").inner_text().splitlines()),
                   2, "the failed motor's CUSUM shown over its threshold")
        screenshot(page, "ui-fault")
        commands_as_the_state_allows(page, api.status)  # recovering from the fault (or landed from it)
        page.get_by_role("button", name="Motors healthy").scroll_into_view_if_needed()  # the panel scrolled down
        stop = page.locator("#beavis-estop")  # still on screen, and on top
        assert stop.is_visible() and stop.evaluate(ON_TOP), "the emergency stop is not on screen"
        stop.click()
        eventually(lambda: _state(api) == "emergency_stopped", PAGE_S, "the emergency stop from the page")
        commands_as_the_state_allows(page, api.status)
    assert browser.outside == []


@pytest.mark.timeout(240)
def test_a_second_page_only_watches_until_it_takes_over(tmp_path, short_flight) -> None:
    killed = tmp_path / "logs" / "beavis-20261201-120000-flight.mcap"  # a station killed mid-flight left it
    killed.parent.mkdir()
    cut = short_flight.read_bytes()[: short_flight.stat().st_size * 2 // 3]
    killed.write_bytes(cut)
    with served(tmp_path) as (url, _), chromium() as browser:
        first, second = browser.page(url), browser.page(url)
        # (With two pages drawing in software WebGL, Playwright's click waits for input to pass a
        # busy page's frame pipeline, past 30 s on CI; the page's own click event is what a user's
        # click delivers, as for the folders below.)
        first.get_by_role("button", name="Take control").dispatch_event("click")
        arm_first = first.get_by_role("button", name="Arm", exact=True)
        arm_second = second.get_by_role("button", name="Arm", exact=True)
        eventually(lambda: not arm_first.is_disabled(), PAGE_S, "the first page in control")
        eventually(lambda: second.get_by_text("holds the lease").count() > 0, PAGE_S, "the second page observing")
        panel_stop = second.locator("button:not(#beavis-estop)", has_text="EMERGENCY STOP")
        assert arm_second.is_disabled() and panel_stop.is_disabled()
        eventually(lambda: second.locator("#beavis-estop").is_disabled(), PAGE_S,
                   "the always-visible stop disabled too")
        eventually(lambda: not first.locator("#beavis-estop").is_disabled(), PAGE_S, "the pilot's own stop enabled")
        second.get_by_role("button", name="Take control").dispatch_event("click")
        eventually(lambda: not arm_second.is_disabled(), PAGE_S, "the second page in control after taking over")
        eventually(lambda: arm_first.is_disabled(), PAGE_S, "the first page back to observing")
        events = httpx.get(url + "/api/v1/events").json()
        assert any(e["kind"] == "lease" and "took the pilot lease over" in e["reason"] for e in events)
        for page in (first, second):
            tab(page, "Vehicle")
            for folder in ("beavis", "motorPowerSet"):  # (a click without Playwright's wait for a still
                page.get_by_text(folder, exact=True).dispatch_event("click")  # page: seconds each)
        watchdog = second.get_by_label("watchdogMs")
        watchdog.fill("400")
        watchdog.press("Enter")
        eventually(lambda: _param(url, "beavis.watchdogMs") == 400, PAGE_S, "a parameter written from the page")
        eventually(lambda: first.get_by_label("watchdogMs").input_value() == "400", PAGE_S, "the observer seeing it")
        assert first.get_by_label("watchdogMs").is_disabled()
        enable = second.get_by_label("enable")
        enable.fill("300")  # a uint8_t: the API's range check refuses it, and the page says so
        enable.press("Enter")
        eventually(lambda: second.get_by_text("Parameter motorPowerSet.enable not set").count() > 0, PAGE_S, "the 422")
        eventually(lambda: enable.input_value() == "0", PAGE_S, "the field back at the vehicle's value")
        assert _param(url, "motorPowerSet.enable") == 0
        tab(second, "Logs")
        eventually(lambda: second.get_by_text(re.compile(r"recording to beavis-.*-ground\.mcap")).count() > 0, PAGE_S,
                   "what the recorder writes to, in the Logs pane")
        link = second.get_by_role("link", name=re.compile(r"^beavis-.*\.mcap$")).first
        eventually(lambda: link.count() > 0, PAGE_S, "the flight being recorded listed in Logs")
        log = second.request.get(url + str(link.get_attribute("href")))  # with the page's cookie, as a click would
        assert log.status == 200 and log.body()[:8] == b"\x89MCAP0\r\n"
        name = str(link.get_attribute("href")).rsplit("/", 1)[1]
        hrefs = second.eval_on_selector_all("a", "links => links.map(a => a.getAttribute('href'))")
        assert {f"/api/v1/logs/{name}/report", f"/api/v1/logs/{name}/export?format=csv"} <= set(hrefs)
        assert second.get_by_text(f"{killed.name}").count() > 0 and second.get_by_text("unfinished").count() > 0
        second.get_by_role("button", name="Recover unfinished logs").click()
        eventually(lambda: second.get_by_text("Log recovered").count() > 0, 10, "the recovery said in the page")
        assert killed.read_bytes() == cut  # untouched
        recovered = killed.with_name(killed.stem + ".recovered.mcap")
        assert recovered.exists() and verify(recovered).messages > 0
        eventually(lambda: second.get_by_role("button", name="Recover unfinished logs").count() == 0
                   or not second.get_by_role("button", name="Recover unfinished logs").is_visible(), 10,
                   "nothing left to recover")
    assert browser.outside == []


@pytest.mark.timeout(120)
def test_a_full_disk_shows_in_the_page_and_the_flight_goes_on(tmp_path) -> None:
    """The log directory's disk fills in flight (RLIMIT_FSIZE on the station): recording stops,
    the page says why in red at once, and the vehicle goes on answering and flying. (Armed before
    it fills: with the recorder stopped, the pre-flight checklist refuses to arm.)"""
    with served(tmp_path, file_size_limit=300_000) as (url, _), chromium() as browser:
        pilot = Pilot(url)
        pilot.wait_calibrated()
        pilot.ok("POST", "/commands/arm")
        pilot.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        page = browser.page(url)
        stopped = re.compile(r"recording stopped: cannot write beavis-.*(ground|flight)")
        eventually(lambda: page.get_by_text(stopped).count() > 0, 90, "the recorder's alarm in the page")
        tab(page, "Logs")
        eventually(lambda: page.get_by_text(re.compile(r"■ recording stopped")).count() > 0, PAGE_S,
                   "the Logs pane's line")
        screenshot(page, "ui-disk-full")
        status = httpx.get(url + "/api/v1/vehicle").json()
        assert status["state"] == "holding" and status["link"]["connected"], status
        before = httpx.get(url + "/api/v1/loop").json()["ticks_total"]
        time.sleep(1.0)
        loop = httpx.get(url + "/api/v1/loop").json()
        assert loop["ticks_total"] - before > 50, loop  # the loop flies on
    assert browser.outside == []


def _param(url: str, name: str) -> float:
    return float(httpx.get(f"{url}/api/v1/params/{name}").json()["value"])


def _project(p: tuple[float, float, float], width: int = 1400, height: int = 900) -> tuple[float, float]:
    """Where a world point is on the page, seen from the view's initial camera (4, -4, 3) looking at
    (0, 0, 1), +z up, 75 degrees of vertical field (viser's default)."""
    cam, look = np.array([4.0, -4.0, 3.0]), np.array([0.0, 0.0, 1.0])
    f = (look - cam) / np.linalg.norm(look - cam)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(p) - cam
    t = np.tan(np.radians(75.0) / 2)
    return width / 2 + (d @ r) / (d @ f) / t * height / 2, height / 2 - (d @ u) / (d @ f) / t * height / 2


def _trail_pixels(bgr: np.ndarray) -> np.ndarray:
    """Which pixels are the trail's (scene.py: RGB 70, 70, 230, lighter where the half-resolution
    view blurs it into the white background or the grey grid). Its red and green are equal, which
    tells it from the planned path's blue (editor.py: 40, 110, 230, green well above red) and from
    the geofence's."""
    b, g, r = (bgr[..., k].astype(int) for k in range(3))  # (OpenCV's order)
    return (abs(r - g) <= 20) & (b > 150) & (b - g > 60)


def _trail_near(shot: np.ndarray, p: tuple[float, float, float], radius_px: int = 30) -> bool:
    """Pixels of the trail's colour around where p is on the page."""
    x, y = (int(round(v)) for v in _project(p))
    patch = shot[max(y - radius_px, 0):y + radius_px, max(x - radius_px, 0):x + radius_px]
    return int(_trail_pixels(patch).sum()) >= 6


def test_the_trail_check_sees_the_trail_and_not_the_planned_path() -> None:
    """The flown trail is judged by colour where the plan's path lies too: the plan's blue, the
    geofence's and the floor, alone or blurred into the floor, must not pass for the trail."""
    def bgr(rgb: tuple[int, ...], weight: float, behind: int) -> np.ndarray:
        return np.array([[np.round(weight * np.array(rgb[::-1]) + (1 - weight) * behind)]])

    for behind in (255, 200):  # the background, the grid
        for weight in (1.0, 0.7, 0.4):
            assert _trail_pixels(bgr(TRAIL_COLOUR, weight, behind)).all(), (weight, behind)
            for other in (WAYPOINT_COLOUR, SELECTED_COLOUR, FENCE_COLOUR, (behind,) * 3):
                assert not _trail_pixels(bgr(other, weight, behind)).any(), (other, weight, behind)


def _mission(url: str) -> dict:
    listed = httpx.get(url + "/api/v1/missions").json()
    assert len(listed) == 1, listed
    return httpx.get(url + f"/api/v1/missions/{listed[0]['id']}").json()


@pytest.mark.timeout(300)
def test_waypoints_are_planned_in_3d_and_the_mission_flies_from_the_page(tmp_path) -> None:
    with served(tmp_path) as (url, _), chromium() as browser:
        page = browser.page(url)
        tab(page, "Plan")  # planned on Plan
        page.mouse.click(*_project((1.0, 1.0, 0.0)))  # a click on the floor adds a waypoint there
        eventually(lambda: len(httpx.get(url + "/api/v1/missions").json()) == 1, PAGE_S, "the planned mission stored")
        w = _mission(url)["waypoints"][0]
        assert abs(w["x"] - 1.0) < 0.1 and abs(w["y"] - 1.0) < 0.1 and w["z"] == 1.2
        page.mouse.click(*_project((0.0, 1.0, 0.0)))
        eventually(lambda: len(_mission(url)["waypoints"]) == 2, PAGE_S, "a second waypoint")
        # A drag of the first one's upward handle (its arrow head, 0.45 m up) lifts it.
        time.sleep(1.5)  # (the page draws the redrawn gizmos)
        x, y = _project((w["x"], w["y"], w["z"] + 0.45))
        page.mouse.move(x, y)
        time.sleep(0.3)
        page.mouse.down()
        for k in range(10):
            page.mouse.move(x, y - 4 * (k + 1))
            time.sleep(0.05)
        page.mouse.up()
        eventually(lambda: _mission(url)["waypoints"][0]["z"] > 1.3, PAGE_S, "the first waypoint lifted by its gizmo")
        page.mouse.click(*_project((-3.5, -1.0, 0.0)))  # outside the geofence (+-3 m): refused, and said so
        eventually(lambda: page.get_by_text("lies outside the geofence").count() > 0, PAGE_S, "the 422 shown")
        assert len(_mission(url)["waypoints"]) == 2
        eventually(lambda: page.get_by_text("feasible").count() > 0, PAGE_S, "the energy check on Plan")
        tab(page, "Fly")  # and flown on Fly
        page.get_by_role("button", name="Take control").click()  # planning needed no lease; flying does
        eventually(lambda: not page.get_by_role("button", name="Arm", exact=True).is_disabled(), PAGE_S, "in control")
        eventually(lambda: httpx.get(url + "/api/v1/vehicle").json()["calibrated"], 15, "calibrated")
        confirm(page, "Arm")
        eventually(lambda: httpx.get(url + "/api/v1/vehicle").json()["state"] == "armed", PAGE_S, "armed")
        confirm(page, "Start mission")
        vehicle = lambda: httpx.get(url + "/api/v1/vehicle").json()  # noqa: E731
        eventually(lambda: vehicle()["state"] == "mission", 10, "flying the mission")
        commands_as_the_state_allows(page, vehicle)
        landed = lambda: httpx.get(url + "/api/v1/vehicle").json()["state"] == "landed"  # noqa: E731
        eventually(landed, 150, "the mission flown and landed")
        status = httpx.get(url + "/api/v1/vehicle").json()
        assert status["mission"]["phase"] == "done" and [r["waypoint"] for r in status["mission"]["reached"]] == [1, 2]
        shot = screenshot(page, "ui-mission-flown")
        lifted = _mission(url)["waypoints"][0]["z"]
        assert _trail_near(shot, (0.5, 1.0, (lifted + 1.2) / 2))  # the trail along the leg from 1 to 2
        assert _trail_near(shot, (0.0, 0.0, 0.6))  # and up from the take-off point
        assert not _trail_near(shot, (-1.5, -1.5, 1.2))  # nowhere it did not fly
    assert browser.outside == []


@pytest.mark.timeout(180)
def test_a_vehicle_at_low_charge_shows_it_in_the_battery_pane_and_says_so(tmp_path) -> None:
    with served(tmp_path, "--sim-battery-pct", "15") as (url, _), chromium() as browser:
        page = browser.page(url)
        eventually(lambda: page.get_by_text("LOW").count() > 0, 15, "the low state in the battery pane")
        eventually(lambda: page.get_by_text("Battery low").count() > 0, PAGE_S, "the low-battery notification")
        screenshot(page, "ui-low-battery")
    assert browser.outside == []


@pytest.mark.timeout(300)
def test_bench_ui_measures_what_a_page_receives() -> None:
    """The benchmark's figures come from real pages (every pose matched to its telemetry sample in
    the flight log); its targets are checked by running it, not here."""
    out = subprocess.run([sys.executable, "-m", "groundstation", "bench", "ui", "--json", "--browsers", "1",
                          "--seconds", "5"], capture_output=True, text=True, timeout=280)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout)
    for key in ("pose_hz_p50", "pane_hz_p50", "latency_ms_p50", "latency_ms_p95", "loop_p99_ms_baseline",
                "loop_p99_ms_loaded"):
        assert got[key] > 0, key
    matched, received = (int(v) for v in got["poses_matched"].split("/"))
    assert got["browsers"] == 1 and received > 50 and matched == received
    assert got["requests_off_loopback"] == []


def test_serve_open_starts_the_users_browser_at_its_url(tmp_path, monkeypatch) -> None:
    opened = tmp_path / "opened"
    browser = tmp_path / "browser"  # stands for the user's browser: Python's webbrowser runs $BROWSER
    browser.write_text(f'#!/bin/sh\necho "$1" > {opened}\n')
    browser.chmod(0o755)
    monkeypatch.setenv("BROWSER", str(browser))
    with served(tmp_path, "--open") as (url, _):
        eventually(lambda: opened.exists() and opened.read_text().strip() == url + "/", 15, "the browser opened")
