"""Debian's Chromium, headless, under Playwright (the Python package; its own browser download is
never used): pages of the station's one URL with every request off loopback refused and noted.
Shared by `bench ui` and the browser tests. Playwright is a test and bench dependency only."""

from __future__ import annotations

import time
from typing import Any
from urllib.parse import urlparse

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1400, "height": 900}
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def launch(playwright: Any) -> Any:
    """The headless browser (a clear error when Chromium is not installed)."""
    try:
        return playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    except Exception as exc:  # playwright's own error type names the path; ours says what to do
        raise SystemExit(f"beavis-gs: cannot start Chromium at {CHROMIUM} (apt-get install chromium): {exc}") from None


def open_page(browser: Any, url: str, outside: list[str], on_page: Any = None, timeout_s: float = 60.0,
              viewport: dict[str, int] | None = None, settle_s: float = 3.0) -> Any:
    """A new page of the station, its 3D canvas up and its panes drawn, within `timeout_s` for each
    step, then `settle_s` for its first frames;
    requests leaving loopback are aborted and their URLs appended to `outside`. `on_page(page)`
    runs before it loads."""
    context = browser.new_context(viewport=viewport or VIEWPORT)

    def guard(route: Any) -> None:
        request_url = route.request.url
        if request_url.startswith(("blob:", "data:")) or urlparse(request_url).hostname in LOOPBACK:
            route.continue_()
        else:
            outside.append(request_url)
            route.abort()

    context.route("**/*", guard)
    page = context.new_page()
    if on_page is not None:
        on_page(page)
    page.goto(url, timeout=timeout_s * 1000)
    page.wait_for_selector("canvas", timeout=timeout_s * 1000)
    page.get_by_text("Battery").first.wait_for(timeout=timeout_s * 1000)
    time.sleep(settle_s)  # WebGL in software draws its first frames
    return page
