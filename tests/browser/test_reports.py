"""The flight report and the campaign reports in Debian's Chromium: a real flight (a rotor fault
injected mid-mission) reported through the API and the command line, a real campaign through
`campaign --report`, each opened with nothing leaving the machine, its plots drawn."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any, cast
from urllib.parse import urlparse

import cv2
import httpx
import numpy as np
import pytest
from playwright.sync_api import Browser, Page, sync_playwright

from groundstation.programs.bench.chromium import LOOPBACK, VIEWPORT, launch
from tests.pages import ARTIFACTS, colours, eventually
from tests.stations import Pilot, answer_of, cli, follow, is_event, served

MISSION3: dict[str, Any] = {
    "name": "three",
    "geofence": {"min": [-2.0, -2.0, 0.0], "max": [2.0, 2.0, 2.5]},
    "recovery": [0.0, 0.0, 1.0],
    "waypoints": [{"x": 0.6, "y": 0.0, "z": 1.0, "hold_s": 1.0, "speed_mps": 0.4},
                  {"x": 0.6, "y": 0.6, "z": 1.3, "hold_s": 1.0, "speed_mps": 0.4},
                  {"x": 0.0, "y": 0.6, "z": 1.1, "hold_s": 1.0, "speed_mps": 0.4}],
}


FLIGHT_PLOTS = 7  # top view, 3D, altitude, battery, duty cycle, fault timeline, link


def open_report(browser: Browser, url: str, requests: list[str]) -> Page:
    """The report in a new page; every request it makes is noted, and any not to a file, data or
    loopback is refused (a report must need none)."""
    context = browser.new_context(viewport=cast(Any, VIEWPORT))

    def guard(route: Any) -> None:
        u = route.request.url
        if u.startswith(("file:", "data:")) or urlparse(u).hostname in LOOPBACK:
            route.continue_()
        else:
            route.abort()

    context.route("**/*", guard)
    page = context.new_page()
    page.on("request", lambda r: requests.append(r.url))
    page.goto(url)
    page.wait_for_selector("svg.plot")
    return page


def off_the_machine(requests: list[str]) -> list[str]:
    return [u for u in requests if not (u.startswith(("file:", "data:")) or urlparse(u).hostname in LOOPBACK)]


def plots_drawn(page: Page, name: str) -> np.ndarray:
    """Every plot's size on the page (each asserted to be a real plot), and the page's full
    screenshot kept as test-artifacts/`name`.png, as pixels."""
    plots = page.locator("svg.plot")
    for i in range(plots.count()):
        box = plots.nth(i).bounding_box()
        assert box is not None and box["width"] > 300 and box["height"] > 150, (i, box)
        shot = cv2.imdecode(np.frombuffer(plots.nth(i).screenshot(), np.uint8), cv2.IMREAD_COLOR)
        assert shot is not None and shot.std() > 15, f"plot {i} is blank"
    ARTIFACTS.mkdir(exist_ok=True)
    png = page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
    pixels = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert pixels is not None
    return np.asarray(pixels)


def fly_with_a_fault(url: str) -> None:
    """Three waypoints; motor 2 fails on the way to the third; recovery and touchdown."""
    p = Pilot(url)
    mid = p.ready(copy.deepcopy(MISSION3))
    with p.stream("/session/event", rate_hz=10) as ws:
        p.ok("POST", "/commands/start", json={"mission_id": mid})
        follow(ws, lambda m: is_event(m, reason="reached waypoint 2"), 60)
        p.ok("POST", "/inject/motor", json={"motor": 2, "health": 0.0})
        follow(ws, lambda m: is_event(m, from_state="fault_recovery", to_state="landed"), 60)


@pytest.mark.timeout(240)
def test_a_flight_report_from_the_api_and_the_command_line_opens_offline_with_its_plots(tmp_path: Path) -> None:
    with served(tmp_path) as (url, _):
        fly_with_a_fault(url)
        (flight,) = (tmp_path / "logs").glob("*-flight.mcap")
        api = httpx.Client(base_url=url + "/api/v1", timeout=30.0)  # (reading needs no lease)
        report = f"/logs/{flight.name}/report"
        eventually(lambda: answer_of(api.get(report)).status_code == 200, 60, "the flight's report, once closed")
        r = answer_of(api.get(report))
        assert r.headers["content-type"].startswith("text/html")
        page_html = r.text
        assert page_html.count('class="plot"') == FLIGHT_PLOTS
        for phase in ("take-off", "leg 1: to waypoint 1", "hold at waypoint 1", "fault recovery"):
            assert f"<td>{phase}</td>" in page_html, phase
        assert "2 of 3" in page_html and "<script" not in page_html
        predicted = httpx.get(url + "/api/v1/vehicle").json()["flight"]["predicted_energy_mAh"]
        assert predicted and (f'<td>predicted energy (mAh)</td><td class="num">{predicted:g}</td>'
                              in page_html)  # the station's own pre-flight check, as the log carries it
        assert api.get("/logs/nothing-here.mcap/report").status_code == 404
        assert api.get("/logs/..%2F..%2Fetc%2Fpasswd.mcap/report").status_code == 404
        (tmp_path / "logs" / "junk.mcap").write_text("not a log")
        bad = answer_of(api.get("/logs/junk.mcap/report"))
        assert bad.status_code == 422 and "not an MCAP file" in bad.json()["detail"], bad.text
        (ground,) = [p for p in (tmp_path / "logs").glob("*-ground.mcap")]
        assert answer_of(api.get(f"/logs/{ground.name}/report")).status_code == 422  # open, unfinished: none
        requests: list[str] = []
        with sync_playwright() as pw:
            browser = launch(pw)
            try:
                page = open_report(browser, url + "/api/v1" + report, requests)
                assert page.locator("svg.plot").count() == FLIGHT_PLOTS
                shot = plots_drawn(page, "flight-report")
            finally:
                browser.close()
    assert requests and off_the_machine(requests) == [], requests
    assert shot.std() > 20 and colours(shot) > 500

    made = cli("logs", "report", str(flight))  # the command line, beside the log by default
    out = flight.with_name(flight.stem + ".report.html")
    assert made.returncode == 0, made.stderr
    assert made.stdout.strip() == str(out) and out.read_text().count('class="plot"') == FLIGHT_PLOTS
    before = out.read_bytes()
    again = cli("logs", "report", str(flight))
    assert again.returncode == 1 and "exists already" in again.stderr and again.stdout == ""
    assert out.read_bytes() == before  # never overwritten


@pytest.mark.timeout(120)
def test_a_campaign_report_draws_the_papers_figure_and_opens_offline(tmp_path: Path) -> None:
    out = tmp_path / "altitude-step.html"
    run = cli("campaign", "altitude-step", "--n", "16", "--quiet", "--report", str(out))
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)  # the JSON on stdout as before, with the trials' samples added
    assert result["n"] == 16 and len(result["response_times_s"]) == 16 - result["not_back_in_10_s"]
    assert result["response_p90_s"] is not None and result["paper"] == {"response_p90_s": 2.1}
    page_html = out.read_text()
    assert "CDF of the response time" in page_html and "the paper: 90 % within 2.1 s" in page_html
    requests: list[str] = []
    with sync_playwright() as pw:
        browser = launch(pw)
        try:
            page = open_report(browser, out.as_uri(), requests)
            assert page.locator("svg.plot").count() >= 2  # the CDF, ours against the paper's p90
            shot = plots_drawn(page, "campaign-report")
        finally:
            browser.close()
    assert requests and off_the_machine(requests) == [], requests
    assert shot.std() > 20
