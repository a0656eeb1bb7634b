"""The browser UI in Debian's Chromium against a real `serve` on the emulated vehicle: the scene
draws, the pilot flies from the panes, observers only watch, and nothing leaves the machine."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from tests.browser import chromium, eventually, screenshot
from tests.service import Pilot, served

pytestmark = pytest.mark.realtime


def _state(api: Pilot) -> str:
    return str(api.status()["state"])


@pytest.mark.timeout(300)
def test_the_pilot_flies_from_the_page_and_stops_it(tmp_path) -> None:
    with served(tmp_path) as (url, _), chromium() as browser:
        api = Pilot(url, "watcher")  # takes the lease first: the page starts as an observer
        page = browser.page(url)
        shot = screenshot(page, "ui-start")
        assert shot.std() > 20 and len(np.unique(shot.reshape(-1, 3), axis=0)) > 500  # a drawn scene, not blank
        arm = page.get_by_role("button", name="Arm", exact=True)
        assert arm.is_disabled() and page.get_by_text("observing: watcher holds the lease").is_visible()
        page.get_by_role("button", name="Take control").click()
        eventually(lambda: not arm.is_disabled(), 5, "the controls enabled after taking the lease")
        assert page.get_by_text("you hold the lease").is_visible()
        api.wait_calibrated()
        arm.click()
        eventually(lambda: _state(api) == "armed", 5, "armed from the page")
        battery = page.get_by_text(" mAh used").first
        before = battery.inner_text()
        plot_before = page.locator(".uplot").first.screenshot()
        page.get_by_role("button", name="Take off").click()
        eventually(lambda: _state(api) == "holding", 5, "taking off from the page")
        eventually(lambda: api.status()["position_m"][2] > 0.8, 30, "climbing")
        assert battery.inner_text() != before  # the battery drains in flight, and the pane says so
        assert page.locator(".uplot").first.screenshot() != plot_before  # the altitude plot moves
        page.get_by_text("Inject (simulator)").click()
        page.get_by_role("button", name="Fail motor").click()
        t_fault = time.monotonic()
        alarm = page.get_by_text("ROTOR FAULT: motor 1")
        eventually(lambda: alarm.count() > 0, 10, "the rotor-fault alarm")
        assert time.monotonic() - t_fault <= 2.0  # detection (p90 0.6 s in campaign faults) plus the pane's refresh
        assert page.get_by_text("M1 FAILED").is_visible()
        screenshot(page, "ui-fault")
        page.get_by_role("button", name="EMERGENCY STOP").click()
        eventually(lambda: _state(api) == "emergency_stopped", 5, "the emergency stop from the page")
    assert browser.outside == []


@pytest.mark.timeout(240)
def test_a_second_page_only_watches_until_it_takes_over(tmp_path) -> None:
    with served(tmp_path) as (url, _), chromium() as browser:
        first, second = browser.page(url), browser.page(url)
        first.get_by_role("button", name="Take control").click()
        arm_first = first.get_by_role("button", name="Arm", exact=True)
        arm_second = second.get_by_role("button", name="Arm", exact=True)
        eventually(lambda: not arm_first.is_disabled(), 5, "the first page in control")
        eventually(lambda: second.get_by_text("holds the lease").count() > 0, 5, "the second page observing")
        assert arm_second.is_disabled() and second.get_by_role("button", name="EMERGENCY STOP").is_disabled()
        second.get_by_role("button", name="Take control").click()
        eventually(lambda: not arm_second.is_disabled(), 5, "the second page in control after taking over")
        eventually(lambda: arm_first.is_disabled(), 5, "the first page back to observing")
        events = httpx.get(url + "/api/v1/events").json()
        assert any(e["kind"] == "lease" and "took the pilot lease over" in e["reason"] for e in events)
    assert browser.outside == []
