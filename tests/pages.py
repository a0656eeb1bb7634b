"""The browser tests' Chromium (groundstation.programs.bench.chromium: Debian's, headless, loopback only),
screenshots kept as artifacts, and waiting for what a page shows."""

from __future__ import annotations

import base64
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
from playwright.sync_api import Browser, Locator, Page, sync_playwright

from groundstation.programs.bench.chromium import launch, open_page
from tests.waiting import eventually  # noqa: F401 - (the browser tests' way to wait, re-exported)

# How long a page may take to show what the station did, or to deliver a click: with two pages in
# software WebGL on a 2-core CI machine, a page freshly opened took more than 5 s to show its lease.
# (A wait, not a timing claim: the figures a user feels are `bench ui`'s.)
PAGE_S = 20.0
# How long Playwright waits for the page to act (a click delivered, a screenshot's next frame): a
# page drawn in software beside a busy program took over 30 s, Playwright's default, for either.
ACT_S = 120.0

ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"  # screenshots kept after the run (not in git)


# The pages under test draw at most 2 frames a second, the 3D view at half resolution (viser's own
# `fixedDpr` setting). Software WebGL (SwiftShader) draws as fast as the scene changes, about 0.4 s
# of CPU a frame at full size, and would take every core it can get: the station under test
# starved, and clicks and screenshots waited behind queued frames. What is drawn is the same.
# (Chromium has no frame-rate cap of its own, so the page's requestAnimationFrame skips frames;
# every callback of a frame still runs.)
MAX_FPS = 2.0
DPR = 0.5
THROTTLE = """(() => { const raf = window.requestAnimationFrame.bind(window); let last = -1e9;
    const skipping = cb => raf(t => { if (t === last || t - last >= %f) { last = t; cb(t); } else { skipping(cb); } });
    window.requestAnimationFrame = skipping; })()""" % (1000.0 / MAX_FPS - 2.0)


class Chromium:
    def __init__(self, browser: Browser) -> None:
        self.browser = browser
        self.outside: list[str] = []  # requests that tried to leave the machine

    def page(self, url: str, on_page: Callable[[Page], None] | None = None, token: str | None = None,
             viewport: dict[str, int] | None = None) -> Page:
        """A new page of the station (opened with `token` where the station has one, at `viewport`),
        its 3D canvas up and settled; `on_page(page)` before it loads."""

        def before_load(page: Page) -> None:
            page.add_init_script(THROTTLE)
            if on_page is not None:
                on_page(page)

        query = f"/?fixedDpr={DPR}" + (f"&token={token}" if token else "")
        page: Page = open_page(self.browser, url + query, self.outside, before_load, viewport=viewport)
        page.set_default_timeout(ACT_S * 1000)
        return page


@contextmanager
def chromium() -> Iterator[Chromium]:
    with sync_playwright() as pw:
        browser = launch(pw)
        try:
            yield Chromium(browser)
        finally:
            browser.close()


def screenshot(page: Page, name: str) -> np.ndarray:
    """The page as BGR pixels; also kept in test-artifacts/."""
    ARTIFACTS.mkdir(exist_ok=True)
    png = page.screenshot(path=str(ARTIFACTS / f"{name}.png"))
    pixels = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert pixels is not None
    return np.asarray(pixels)


def pixels_of(page: Page, element: Locator) -> np.ndarray:
    """The page's BGR pixels where `element` is. (Not the element's own screenshot: that waits for
    it to hold still over two frames, which a live picture or plot on a page drawn in software
    seldom does.)"""
    element.evaluate("e => e.scrollIntoView({ block: 'nearest' })")
    box = element.bounding_box()
    assert box is not None, "the element is not on the page"
    pixels = cv2.imdecode(np.frombuffer(page.screenshot(clip=box), np.uint8), cv2.IMREAD_COLOR)
    assert pixels is not None
    return np.asarray(pixels)


def picture_of(image: Locator) -> np.ndarray:
    """An <img>'s picture as the page decoded it, BGR: drawn onto a canvas of the page and read
    back, so no screenshot and no wait for the page's next frame."""
    url = image.evaluate("""i => { const c = document.createElement('canvas');
        c.width = i.naturalWidth; c.height = i.naturalHeight; c.getContext('2d').drawImage(i, 0, 0);
        return c.toDataURL('image/png'); }""")
    pixels = cv2.imdecode(np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR)
    assert pixels is not None, "the picture does not decode"
    return np.asarray(pixels)


def colours(pixels: np.ndarray) -> int:
    """How many distinct colours a BGR image has (a drawn scene has hundreds, a blank page few)."""
    packed = (pixels[..., 0].astype(np.uint32) << 16) | (pixels[..., 1].astype(np.uint32) << 8) | pixels[..., 2]
    return len(np.unique(packed))


def tab(page: Page, name: str) -> None:
    """One of the cockpit's tabs (Fly, Plan, Logs, Vehicle) shown. (viser's tabs take a press or a
    key: the page's own key event, as for the folders, without Playwright's wait for a still page.)"""
    t = page.get_by_role("tab", name=name, exact=True)
    t.dispatch_event("keydown", {"key": "Enter"})
    eventually(lambda: t.get_attribute("aria-selected") == "true", PAGE_S, f"the {name} tab shown")


def confirm(page: Page, label: str) -> None:
    """A command that asks for a confirmation: its button pressed, then the slider dragged all the
    way (as a pilot's finger does; a click at its end alone is refused). A slide whose first step
    the slider did not follow is made again once, from where the slider is then, as a pilot whose
    reach missed would (the pane may still be laying out when the slider shows)."""
    page.get_by_role("button", name=label, exact=True).click()
    thumb = page.get_by_role("slider")
    thumb.wait_for(state="visible", timeout=5000)
    thumb.scroll_into_view_if_needed()
    read: list[str] = []  # the values the page showed, for the message should it fail
    if not _slide(page, thumb, read, give_up_early=True):
        _slide(page, thumb, read, give_up_early=False)


def _slide(page: Page, thumb: Locator, read: list[str], give_up_early: bool) -> bool:
    """One slide from the thumb to past the track's end, each step seen by the page before the next
    (as a finger's slide is: a page busy drawing in software would otherwise run the moves
    together); False if the first step was not followed and `give_up_early`."""
    knob, track = thumb.bounding_box(), thumb.locator("xpath=..").bounding_box()
    assert knob is not None and track is not None
    x, y = knob["x"] + knob["width"] / 2, knob["y"] + knob["height"] / 2
    end = track["x"] + track["width"] + 10
    page.mouse.move(x, y)
    page.mouse.down()
    try:
        for k in range(1, 6):
            page.mouse.move(x + k * (end - x) / 5, y)
            early = give_up_early and k == 1
            try:
                eventually(lambda: _slid_to(thumb, 20 * k - 10, k == 5, read), 3.0 if early else PAGE_S,  # noqa: B023
                           "the slider following the drag", every_s=0.05)
            except AssertionError:
                if early:
                    return False
                raise AssertionError(f"the slider did not follow the drag; it read {read}") from None
            page.wait_for_timeout(150)  # (longer than viser's 50 ms between the values it sends)
    finally:
        page.mouse.up()
    return True


def _slid_to(thumb: Locator, value: float, last: bool, read: list[str]) -> bool:
    """The slider at `value` or beyond; at the end of the slide, also gone (the station closes it
    as soon as the end comes, which can be before a locator reads it: read in one go, no wait)."""
    now = str(thumb.evaluate_all("els => els.length ? els[0].getAttribute('aria-valuenow') : 'gone'"))
    if not read or read[-1] != now:
        read.append(now)
    return (last and now == "gone") or (now != "gone" and float(now or 0) >= value)


BUTTONS = {"Arm": "arm", "Disarm": "disarm", "Take off": "takeoff", "Start mission": "start_mission",
           "Pause": "pause", "Resume": "resume", "Skip": "skip", "Return": "return_home", "Land": "land"}


def commands_as_the_state_allows(page: Page, status: Callable[[], dict]) -> None:
    """Every command button enabled exactly when the vehicle's `allowed_commands` (`status()`, the
    API's /vehicle) has it."""
    def matches() -> bool:
        allowed = set(status()["allowed_commands"])
        return all(page.get_by_role("button", name=label, exact=True).is_disabled() == (command not in allowed)
                   for label, command in BUTTONS.items())

    eventually(matches, PAGE_S, f"the buttons as {status()['state']} allows")
