"""The one way the tests wait for something to come true: a check polled until it holds, or an
AssertionError naming what never came."""

from __future__ import annotations

import time
from collections.abc import Callable


def eventually(check: Callable[[], bool], timeout_s: float, what: str, every_s: float = 0.1) -> float:
    """Seconds until `check()` held (AssertionError naming `what` after timeout_s)."""
    t0 = time.monotonic()
    while not check():
        assert time.monotonic() - t0 < timeout_s, f"{what}: not within {timeout_s} s"
        time.sleep(every_s)
    return time.monotonic() - t0
