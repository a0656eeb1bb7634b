"""People tracking from the browser: the Camera pane's live frames with the detector's and the
tracker's boxes, Track from the page, a click on the person in the picture picking them, and
Stop; the vehicle follows as the session's state says."""

from __future__ import annotations

import json
import re
import time

import httpx
import pytest
from playwright.sync_api import Locator, Page
from websockets.sync.client import connect

from tests.pages import PAGE_S, chromium, confirm, eventually, picture_of, screenshot
from tests.stations import served


def _camera(page: Page) -> Locator:
    """The Camera pane's picture: the page's image 324 pixels wide (the thermal one is 256)."""
    k = page.locator("img").evaluate_all("imgs => imgs.findIndex((i) => i.naturalWidth === 324)")
    assert k >= 0, "no front camera picture on the page"
    return page.locator("img").nth(k)


def _boxes_drawn(page: Page) -> int:
    """Pixels of the tracker's colours (green, or red for the target) in the Camera pane's picture."""
    bgr = picture_of(_camera(page))
    b, g, r = (bgr[..., k].astype(int) for k in range(3))
    return int((((g > 170) & (r < 120) & (b < 140)) | ((r > 200) & (g < 110) & (b < 110))).sum())


def _state(url: str) -> str:
    return httpx.get(url + "/api/v1/vehicle").json()["state"]


@pytest.mark.timeout(300)
def test_tracking_is_started_picked_and_stopped_from_the_camera_pane(tmp_path) -> None:
    with served(tmp_path, "--sim-camera", "on") as (url, _), chromium() as browser:
        page = browser.page(url)
        page.get_by_role("button", name="Take control").click()
        eventually(lambda: not page.get_by_role("button", name="Arm", exact=True).is_disabled(), PAGE_S, "in control")
        eventually(lambda: page.get_by_text(re.compile(r"tcp://127\.0\.0\.1:\d+ · \d+ frames/s")).count() > 0,
                   PAGE_S, "the camera's stream in the Camera pane")
        eventually(lambda: httpx.get(url + "/api/v1/vehicle").json()["calibrated"], 15, "calibrated")
        confirm(page, "Arm")
        confirm(page, "Take off")
        eventually(lambda: _state(url) == "holding", PAGE_S, "in the air")
        page.wait_for_timeout(3000)  # (up at its height)
        page.get_by_text("Inject (simulator)", exact=True).click()
        page.get_by_role("button", name="Person walking across").click()
        eventually(lambda: page.get_by_text(re.compile(r"· [1-9] in view")).count() > 0, 30,
                   "the person found in the Camera pane")
        track = page.get_by_role("button", name="Track", exact=True)
        eventually(lambda: not track.is_disabled(), PAGE_S, "Track enabled in the air")
        track.click()
        eventually(lambda: _state(url) == "tracking", PAGE_S, "tracking from the page")
        eventually(lambda: page.get_by_text(re.compile(r"tracking person \d+")).count() > 0, 30,
                   "the target in the pane")
        eventually(lambda: _boxes_drawn(page) > 50, PAGE_S, "the tracks' boxes drawn on the frames")
        screenshot(page, "tracking")

        box = _camera(page).bounding_box()
        assert box is not None
        detections = _latest_detections(url)
        ids = detections["track_id"]
        i = ids.index(detections["target_id"]) if detections["target_id"] in ids else 0
        u = (detections["track_x0"][i] + detections["track_x1"][i]) / 2
        v = (detections["track_y0"][i] + detections["track_y1"][i]) / 2
        page.mouse.click(box["x"] + box["width"] * u / 324, box["y"] + box["height"] * v / 324)
        eventually(lambda: any("tracking the person at" in e["reason"] for e in
                               httpx.get(url + "/api/v1/events?limit=50").json()), PAGE_S,
                   "the person picked by a click on the picture")
        page.get_by_role("button", name="Stop tracking").click()
        eventually(lambda: _state(url) == "holding", PAGE_S, "holding once tracking stops")
    assert browser.outside == []


def _latest_detections(url: str, prefer_s: float = 3.0, timeout_s: float = 30.0) -> dict:
    """The newest frame in which the target is, or after `prefer_s` the newest with anyone tracked:
    a slow machine's tracker may have lost the target by now, and a click on anyone picks them."""
    ws_url = url.replace("http://", "ws://") + "/api/v1/ws?topics=/tracking/detections&rate_hz=10"
    start, anyone = time.monotonic(), None
    with connect(ws_url, open_timeout=10) as ws:
        while (waited := time.monotonic() - start) < timeout_s:
            data = json.loads(ws.recv(timeout=10))["data"]
            anyone = data if data["track_id"] else anyone
            if anyone is not None and (anyone is data and data["target_id"] in data["track_id"] or waited > prefer_s):
                return anyone
    raise AssertionError(f"no tracked person on the stream for {timeout_s} s")
