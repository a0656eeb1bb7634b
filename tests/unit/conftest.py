"""The unit tier's rule, enforced: a test here opens no socket, starts no process or subprocess
and never sleeps, so that the tier runs in well under a minute and never waits on the machine.
A test that needs any of them belongs in tests/service."""

from __future__ import annotations

import multiprocessing.process
import os
import socket
import subprocess
import time
from collections.abc import Callable, Iterator
from typing import NoReturn

import pytest

FORBIDDEN: list[tuple[object, str, str]] = [
    (socket.socket, "connect", "opens a socket"),
    (socket.socket, "connect_ex", "opens a socket"),
    (socket.socket, "bind", "opens a socket"),
    (subprocess.Popen, "__init__", "starts a subprocess"),
    (multiprocessing.process.BaseProcess, "start", "starts a process"),
    (time, "sleep", "sleeps"),
]


@pytest.fixture(autouse=True, scope="session")
def _one_opencv_thread() -> None:
    """Two workers on two cores: the person detector's own threads would only take turns with the
    other worker's tests (the campaigns' pool workers run it so, for the same reason)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import cv2

        cv2.setNumThreads(1)


@pytest.fixture(autouse=True, scope="session")
def _fonts_found() -> None:
    """matplotlib's font list, which it makes once per machine by asking fc-list (a subprocess),
    made before the rule holds: the reports' tests draw figures, and a fresh machine has none."""
    import matplotlib.font_manager  # noqa: F401 - (its import is what makes the list)


def _refusal(what: str) -> Callable[..., NoReturn]:
    def refuse(*_args: object, **_kwargs: object) -> NoReturn:
        pytest.fail(f"a unit test {what}: move it to tests/service (tests/unit/conftest.py)", pytrace=True)

    return refuse


@pytest.fixture(autouse=True)
def _in_process_only(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    for owner, name, what in FORBIDDEN:
        monkeypatch.setattr(owner, name, _refusal(what))
    yield
