"""The rooftop survey from the browser: a survey planned by clicks on the floor over the block's
roof F (the transects, footprints, coverage and energy check shown), flown from the page, and
its thermal map seen growing in the scene and the Survey pane."""

from __future__ import annotations

import re
import time

import httpx
import pytest
from playwright.sync_api import Page

from tests.browser.test_ui import _project
from tests.pages import PAGE_S, chromium, confirm, eventually, screenshot, tab
from tests.stations import served

CORNERS = [(-1.8, 0.4), (0.8, 0.4), (0.8, 2.8), (-1.8, 2.8)]  # round roof F (0.2 m, 13 C), clear of E (1.2 m)


def _surveys(url: str) -> list[dict]:
    listed = httpx.get(url + "/api/v1/missions").json()
    if not listed:
        return []
    return httpx.get(url + f"/api/v1/missions/{listed[0]['id']}").json()["surveys"]


def _coverage(page: Page) -> float:
    text = page.get_by_text(re.compile(r"frames mapped · coverage")).first
    if text.count() == 0:
        return -1.0
    m = re.search(r"coverage (\d+) %", text.inner_text())
    return float(m.group(1)) if m else -1.0


def _map_pixels(page: Page) -> int:
    """The canvas's pixels in the map's colours at the cold end (dark purple: the 8 C ground), which
    nothing else in the scene is drawn in."""
    bgr = screenshot(page, "survey-map")
    b, g, r = (bgr[..., k].astype(int) for k in range(3))
    return int(((r < 110) & (g < 50) & (b > 20) & (b < 140) & (b > g + 15)).sum())


@pytest.mark.timeout(300)
def test_a_survey_planned_by_clicks_flies_and_its_map_grows_in_the_scene(tmp_path) -> None:
    with served(tmp_path, "--world", "block") as (url, _), chromium() as browser:
        page = browser.page(url)
        tab(page, "Plan")
        page.get_by_role("button", name="Draw a survey").click()
        for x, y in CORNERS:
            page.mouse.click(*_project((x, y, 0.0)))
            time.sleep(0.3)  # (each click is a round trip to the API from the third corner on)
        eventually(lambda: len(_surveys(url)) == 1 and len(_surveys(url)[0]["polygon"]) == 4, PAGE_S,
                   "the survey's four corners stored")
        for (x, y), (px, py) in zip(CORNERS, _surveys(url)[0]["polygon"], strict=True):
            assert abs(px - x) < 0.15 and abs(py - y) < 0.15
        page.get_by_role("button", name="Finish survey").click()
        eventually(lambda: page.get_by_text(re.compile(r"planned coverage \d+ %")).count() > 0, PAGE_S,
                   "the planned coverage")
        eventually(lambda: page.get_by_text(re.compile(r"its surveys take \d+ frames")).count() > 0, PAGE_S,
                   "the energy check counting the frames")
        screenshot(page, "survey-planned")
        tab(page, "Fly")
        page.get_by_role("button", name="Take control").click()
        eventually(lambda: not page.get_by_role("button", name="Arm", exact=True).is_disabled(), PAGE_S, "in control")
        eventually(lambda: httpx.get(url + "/api/v1/vehicle").json()["calibrated"], 15, "calibrated")
        confirm(page, "Arm")
        before = _map_pixels(page)
        confirm(page, "Start mission")
        eventually(lambda: _coverage(page) > 5.0, 60, "the Survey pane's coverage")
        eventually(lambda: _map_pixels(page) > before + 100, PAGE_S, "the map draped on the floor")
        first, early = _coverage(page), _map_pixels(page)
        eventually(lambda: _coverage(page) > first + 20.0, 60, "the coverage growing")
        eventually(lambda: _map_pixels(page) > early + 200, PAGE_S, "the map growing in the scene")
        eventually(lambda: page.get_by_text(re.compile(r"· 1 roof\(s\) found")).count() > 0, 60,
                   "roof F found in the height map")
        screenshot(page, "survey-flown")
    assert browser.outside == []
