"""How far log work has read: within `counting(callback)`, every log the thread opens with
`open_log` reports the bytes it reads, so a recovery, an export or a report of a large log can
show its progress (the API's jobs, the command line's bar) without the readers knowing of it."""

from __future__ import annotations

import io
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

# How much of its log each work reads, in log sizes (measured): an export checks the log, reads
# its summary and then its messages; a recovery copies it and checks the copy; a report reads it once.
READS = {"export": 3.0, "recovery": 2.0, "report": 1.0, "survey": 3.0}
_here = threading.local()


@contextmanager
def counting(callback: Callable[[int], None]) -> Iterator[None]:
    """`callback(n)` for every n bytes read from a log this thread opens meanwhile."""
    before = getattr(_here, "callback", None)
    _here.callback = callback
    try:
        yield
    finally:
        _here.callback = before


class _Counted(io.FileIO):
    def __init__(self, path: Path, callback: Callable[[int], None]) -> None:
        super().__init__(path, "rb")
        self._callback = callback

    def readinto(self, buffer: bytearray | memoryview) -> int:  # type: ignore[override]
        n = super().readinto(buffer)
        if n:
            self._callback(n)
        return n or 0


def open_log(path: Path) -> BinaryIO:
    """`path` opened for reading (buffered as `open` does), counted where `counting` asks."""
    callback = getattr(_here, "callback", None)
    if callback is None:
        return open(path, "rb")
    return io.BufferedReader(_Counted(path, callback), buffer_size=1 << 16)
