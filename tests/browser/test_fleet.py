"""A fleet in the browser (`serve --vehicles 3`): the Fleet pane's card per vehicle with its state
and who holds its lease, Take control taking every vehicle's lease (one in the air, another
pilot's until then), a vehicle chosen and flown from the panes (the status bar and the Vehicle
tab following it, and Logs its flights and the fleet's summary), land all, and STOP ALL asking
first, naming every vehicle, then stopping them all."""

from __future__ import annotations

import httpx
import pytest
from playwright.sync_api import Page

from tests.pages import PAGE_S, chromium, confirm, eventually, screenshot, tab
from tests.stations import Pilot, served


def _fleet(url: str) -> list[dict]:
    return httpx.get(url + "/api/v1/vehicles").json()


def _state(url: str, vehicle: str) -> str:
    return next(v["status"]["state"] for v in _fleet(url) if v["id"] == vehicle)


def _row(page: Page, vehicle: str) -> str:
    rows = page.locator("tr", has_text=vehicle)
    return rows.first.inner_text() if rows.count() else ""


def _links(page: Page) -> list[str]:
    return page.eval_on_selector_all("a", "links => links.map(a => a.getAttribute('href'))")


@pytest.mark.timeout(300)
def test_the_fleet_list_take_control_of_every_vehicle_fly_one_land_all_and_stop_all(tmp_path) -> None:
    with served(tmp_path, "--vehicles", "3", "--sim-thermal", "off") as (url, _), chromium() as browser:
        other = Pilot(url, "alice", vehicle="b2")  # (b2 flown by a script until the page takes over)
        other.wait_calibrated()
        other.ok("POST", "/commands/arm")
        other.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        page = browser.page(url)
        eventually(lambda: all(v in _row(page, v) for v in ("b1", "b2", "b3")), PAGE_S, "a card per vehicle")
        eventually(lambda: "holding" in _row(page, "b2") and "alice" in _row(page, "b2"), PAGE_S,
                   "b2 in the air, alice's")
        assert "disarmed" in _row(page, "b3") and "nobody" in _row(page, "b3")

        page.get_by_role("button", name="Take control").click()
        eventually(lambda: len({v["pilot"] for v in _fleet(url)}) == 1 and _fleet(url)[0]["pilot"] != "alice"
                   and _fleet(url)[0]["pilot"] is not None, PAGE_S, "every vehicle's lease the page's")
        browser_pilot = _fleet(url)[0]["pilot"]
        eventually(lambda: all(browser_pilot in _row(page, v) for v in ("b1", "b2", "b3")), PAGE_S,
                   "the page's leases in the Fleet pane")

        page.get_by_label("vehicle shown").click()
        page.get_by_role("option", name="b3", exact=True).click()
        status = page.locator('#beavis-status [data-item="state"]')
        eventually(lambda: status.inner_text() == "b3 DISARMED", PAGE_S, "the status bar following b3")
        tab(page, "Vehicle")  # (the Vehicle tab's too: b3's link and logs)
        b3 = next(v for v in _fleet(url) if v["id"] == "b3")
        eventually(lambda: page.get_by_text(b3["status"]["link"]["uri"], exact=True).count() >= 1
                   and page.get_by_text(str(tmp_path / "logs" / "b3"), exact=True).count() >= 1, PAGE_S,
                   "the Station pane showing b3's link and logs")
        tab(page, "Fly")
        confirm(page, "Arm")
        eventually(lambda: _state(url, "b3") == "armed", PAGE_S, "b3 armed from the page")
        confirm(page, "Take off")
        eventually(lambda: _state(url, "b3") == "holding", 30, "b3 in the air")
        assert _state(url, "b1") == "disarmed"  # (the commands went to the vehicle shown, and it alone)
        eventually(lambda: "holding" in _row(page, "b3"), PAGE_S, "b3 holding in the Fleet pane")
        tab(page, "Logs")
        eventually(lambda: "/api/v1/fleet/report" in _links(page) and any(
            h.startswith("/api/v1/vehicles/b3/logs/") and h.endswith("/report") for h in _links(page)), PAGE_S,
                   "b3's logs and the fleet summary in Logs")
        tab(page, "Fly")
        screenshot(page, "fleet")

        page.get_by_role("button", name="Land all").click()
        land = page.get_by_role("button", name="Land b1, b2, b3")
        eventually(lambda: land.count() == 1, PAGE_S, "land all asking first, naming every vehicle")
        land.click()
        eventually(lambda: {_state(url, v) for v in ("b2", "b3")} <= {"landing", "landed"}, PAGE_S,
                   "both vehicles in the air landing")
        refusal = page.locator(".mantine-Notification-root", has_text="b1")  # (on the floor: nothing to land)
        eventually(lambda: refusal.count() >= 1, PAGE_S, "b1's refusal named")

        page.get_by_role("button", name="STOP ALL").click()
        go = page.get_by_role("button", name="Stop b1, b2, b3")
        eventually(lambda: go.count() == 1, PAGE_S, "STOP ALL asking first, naming every vehicle")
        assert all(v["status"]["state"] != "emergency_stopped" for v in _fleet(url))  # (nothing stopped yet)
        go.click()
        eventually(lambda: all(v["status"]["state"] == "emergency_stopped" for v in _fleet(url)), PAGE_S,
                   "every vehicle stopped")
        eventually(lambda: "emergency stopped" in _row(page, "b2"), PAGE_S, "b2 stopped in the Fleet pane")
    assert browser.outside == []
