"""The cockpit: its status bar always in sight (a laptop's 1366x768, a tablet's 1024x768 and
800x1280, on every tab, on top of the scene and the panel) and true to the vehicle (the link's
loss within 0.5 s of the cut); an alarm staying until the pilot closes it and
listed with its severity behind the bar; the pre-flight checklist refusing an arm with the red
item named and allowing it once fixed; the commands enabled as the state table says through a
flight's states."""

from __future__ import annotations

import re
import time

import pytest
from playwright.sync_api import Page

from groundstation.service.ui.console import TABS
from groundstation.service.ui.toasts import INFO_S
from tests.missions import MISSION5
from tests.pages import PAGE_S, chromium, commands_as_the_state_allows, confirm, eventually, screenshot, tab
from tests.stations import Pilot, served

ON_TOP = """e => { const r = e.getBoundingClientRect();
    return r.top >= 0 && r.left >= 0 && r.bottom <= innerHeight && r.right <= innerWidth
        && document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2) === e; }"""
ITEMS = ("state", "battery", "link", "fault", "recording", "lease", "messages")
SCREENS = ((1366, 768), (1024, 768), (800, 1280))
AWAY = {"name": "away", "geofence": {"min": [0.5, 0.5, 0.0], "max": [3.0, 3.0, 3.0]},  # (the take-off point outside)
        "recovery": [1.0, 1.0, 1.0], "waypoints": [{"x": 1.5, "y": 1.5, "z": 1.2}, {"x": 2.0, "y": 1.0, "z": 1.2}]}


def _item(page: Page, name: str) -> str:
    return page.locator(f'#beavis-status [data-item="{name}"]').inner_text()


def _bar_in_sight_and_true(page: Page, pilot: Pilot, size: tuple[int, int]) -> None:
    for name in TABS:
        tab(page, name)
        for item in ITEMS:
            assert page.locator(f'#beavis-status [data-item="{item}"]').evaluate(ON_TOP), (item, name, size)
    state = lambda: pilot.status()["state"].replace("_", " ").upper()  # noqa: E731
    eventually(lambda: _item(page, "state") == state(), PAGE_S, "the state as /vehicle has it")
    eventually(lambda: _item(page, "battery").startswith(f"{round(pilot.status()['battery']['charge_pct'])} %"), PAGE_S,
               "the battery as /vehicle has it")
    eventually(lambda: _item(page, "lease") == "pilot alice" and _item(page, "recording").startswith("REC"), PAGE_S,
               "the lease and the recorder")
    assert _item(page, "link").startswith("link ") and _item(page, "fault") == "no fault"
    for item, opens in (("recording", "Logs"), ("battery", "Fly")):  # each item opens its pane's tab
        page.locator(f'#beavis-status [data-item="{item}"]').click()
        shown = page.get_by_role("tab", name=opens, exact=True)
        eventually(lambda: shown.get_attribute("aria-selected") == "true", PAGE_S, f"{item} opening {opens}")  # noqa: B023


def _the_link_cut_is_an_alarm_until_closed(page: Page, pilot: Pilot) -> None:
    cut = time.monotonic()
    pilot.ok("POST", "/inject/link_cut", json={"duration_s": 3.0})
    eventually(lambda: _item(page, "link") == "LINK LOST", 3, "the link's loss in the status bar", every_s=0.02)
    assert time.monotonic() - cut <= 0.5  # (the station's 0.3 s of silence, then the bar at once)
    eventually(lambda: _item(page, "link").startswith("link "), 10, "the link back in the status bar")
    toast = page.locator(".mantine-Notification-root", has_text="link lost")
    eventually(lambda: toast.count() == 1, PAGE_S, "the link's loss as an alarm")
    page.wait_for_timeout(1000 * (INFO_S + 1))  # (an information toast would have closed by now)
    assert toast.count() == 1
    assert re.fullmatch(r"messages · \d+ alarms?", _item(page, "messages")), _item(page, "messages")
    page.locator('#beavis-status [data-item="messages"]').click()
    listed = page.locator("#beavis-messages li[data-severity=alarm]", has_text="link lost")
    eventually(lambda: listed.count() >= 1, PAGE_S, "the alarm in the messages list, with its severity")
    assert _item(page, "messages") == "messages"  # (seen)
    page.locator('#beavis-status [data-item="messages"]').click()
    toast.locator("button").click()  # acknowledged
    eventually(lambda: toast.count() == 0, PAGE_S, "the alarm gone once closed")


def _the_checklist_refuses_then_allows(page: Page, pilot: Pilot, mid: str) -> None:
    page.get_by_role("button", name="Take control").click()
    eventually(lambda: _item(page, "lease").startswith("pilot browser"), PAGE_S, "the page in control")
    tab(page, "Plan")
    page.get_by_label("stored missions").click()
    page.get_by_role("option", name=re.compile(f"away · {mid}")).click()
    eventually(lambda: page.get_by_text(re.compile(f"^mission {mid}")).count() > 0, PAGE_S,
               "the mission chosen on Plan")
    tab(page, "Fly")
    pilot.wait_calibrated()
    page.get_by_role("button", name="Arm", exact=True).click()
    refusal = page.locator(".mantine-Notification-root", has_text="Not ready to arm")
    eventually(lambda: refusal.count() == 1, PAGE_S, "the arm refused")
    assert "geofence: the vehicle at" in refusal.inner_text() and pilot.status()["state"] == "disarmed"
    assert page.get_by_text(re.compile(r"✘ geofence")).count() == 1  # red in the checklist
    pilot.ok("PUT", f"/missions/{mid}", json=MISSION5)  # fixed (a planner elsewhere)
    eventually(lambda: page.get_by_text(re.compile(r"^ready to arm")).count() == 1, 10, "the checklist green")
    confirm(page, "Arm")
    eventually(lambda: pilot.status()["state"] == "armed", PAGE_S, "armed once the checklist allows it")


@pytest.mark.timeout(300)
def test_the_status_bar_is_in_sight_on_every_tab_and_true_to_the_vehicle(tmp_path) -> None:
    with served(tmp_path) as (url, _), chromium() as browser:
        pilot = Pilot(url, "alice")
        for width, height in SCREENS:
            page = browser.page(url, viewport={"width": width, "height": height})
            _bar_in_sight_and_true(page, pilot, (width, height))
            tab(page, "Fly")
            screenshot(page, f"cockpit-{width}x{height}")
            if (width, height) != SCREENS[-1]:
                page.close()
        _the_link_cut_is_an_alarm_until_closed(page, pilot)
        _the_checklist_refuses_then_allows(page, pilot, pilot.upload(AWAY))
        observer = pilot.status  # (the vehicle as /vehicle has it: no lease needed)
        commands_as_the_state_allows(page, observer)  # armed
        confirm(page, "Take off")
        eventually(lambda: pilot.status()["state"] == "holding", PAGE_S, "in the air")
        commands_as_the_state_allows(page, observer)
        confirm(page, "Land")
        eventually(lambda: pilot.status()["state"] == "landing", PAGE_S, "landing")
        commands_as_the_state_allows(page, observer)
        eventually(lambda: pilot.status()["state"] == "landed", 60, "landed")
        commands_as_the_state_allows(page, observer)
    assert browser.outside == []
