"""Debian's Chromium, headless, driven by Playwright (the Python package; its own browser download is
never used): pages of the station's one URL, every request off loopback refused and counted."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlparse

import cv2
import numpy as np
from playwright.sync_api import Browser, Page, Route, sync_playwright

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"  # screenshots kept after the run (not in git)


class Chromium:
    def __init__(self, browser: Browser) -> None:
        self.browser = browser
        self.outside: list[str] = []  # requests that tried to leave the machine

    def _guard(self, route: Route) -> None:
        url = route.request.url
        host = urlparse(url).hostname
        if url.startswith(("blob:", "data:")) or host in ("127.0.0.1", "localhost", "::1"):
            route.continue_()
        else:
            self.outside.append(url)
            route.abort()

    def page(self, url: str) -> Page:
        """A new page of the station, its 3D canvas up and settled."""
        context = self.browser.new_context(viewport={"width": 1400, "height": 900})
        context.route("**/*", self._guard)
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector("canvas", timeout=60_000)
        page.get_by_text("Battery").first.wait_for(timeout=60_000)
        time.sleep(3.0)  # WebGL in software draws its first frames
        return page


@contextmanager
def chromium() -> Iterator[Chromium]:
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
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


def eventually(check: Callable[[], bool], timeout_s: float, what: str, every_s: float = 0.1) -> float:
    """Seconds until `check()` held (AssertionError naming `what` after timeout_s)."""
    t0 = time.monotonic()
    while not check():
        assert time.monotonic() - t0 < timeout_s, f"{what}: not within {timeout_s} s"
        time.sleep(every_s)
    return time.monotonic() - t0
