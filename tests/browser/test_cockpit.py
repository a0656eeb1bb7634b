"""The cockpit's status bar: always in sight (at a laptop's 1366x768 and a tablet's 1024x768, on
top of the scene and the panel) and true to the vehicle, the link's loss in it within 0.5 s of
the station knowing it."""

from __future__ import annotations

import time

import pytest
from playwright.sync_api import Page

from tests.pages import chromium, eventually, screenshot
from tests.stations import Pilot, follow, served

ON_TOP = """e => { const r = e.getBoundingClientRect();
    return r.top >= 0 && r.left >= 0 && r.bottom <= innerHeight && r.right <= innerWidth
        && document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2) === e; }"""
ITEMS = ("state", "battery", "link", "fault", "recording", "lease")


def _item(page: Page, name: str) -> str:
    return page.locator(f'#beavis-status [data-item="{name}"]').inner_text()


def _bar_in_sight_and_true(page: Page, pilot: Pilot, width: int) -> None:
    for name in ITEMS:
        assert page.locator(f'#beavis-status [data-item="{name}"]').evaluate(ON_TOP), (name, width)
    eventually(lambda: _item(page, "state") == pilot.status()["state"].upper(), 5, "the state as /vehicle has it")
    eventually(lambda: _item(page, "battery").startswith(f"{round(pilot.status()['battery']['charge_pct'])} %"), 5,
               "the battery as /vehicle has it")
    eventually(lambda: _item(page, "lease") == "pilot alice" and _item(page, "recording").startswith("REC"), 5,
               "the lease and the recorder")
    assert _item(page, "link").startswith("link ") and _item(page, "fault") == "no fault"


@pytest.mark.timeout(300)
def test_the_status_bar_is_in_sight_and_true_to_the_vehicle(tmp_path) -> None:
    with served(tmp_path) as (url, _), chromium() as browser:
        pilot = Pilot(url, "alice")
        for width, height in ((1366, 768), (1024, 768)):
            page = browser.page(url, viewport={"width": width, "height": height})
            _bar_in_sight_and_true(page, pilot, width)
            screenshot(page, f"cockpit-{width}x{height}")
        with pilot.stream("/link/event") as events:
            pilot.ok("POST", "/inject/link_cut", json={"duration_s": 3.0})
            follow(events, lambda m: m["data"]["connected"] is False, 5)
            known = time.monotonic()  # the station knows (its link's own detection: docs/SERVICE.md)
            eventually(lambda: _item(page, "link") == "LINK LOST", 3, "the link's loss in the status bar", every_s=0.02)
            assert time.monotonic() - known <= 0.5
        eventually(lambda: _item(page, "link").startswith("link "), 10, "the link back in the status bar")
    assert browser.outside == []
