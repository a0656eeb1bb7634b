"""The unit tier refuses what would make it slow or flaky: a socket, a subprocess, a process, a
sleep (tests/unit/conftest.py)."""

from __future__ import annotations

import multiprocessing
import socket
import subprocess
import sys
import time
from collections.abc import Callable

import pytest


def _bind() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))


def _connect() -> None:
    with socket.socket() as s:
        s.connect(("127.0.0.1", 9))


ACTS: dict[str, Callable[[], object]] = {
    "bind": _bind,
    "connect": _connect,
    "subprocess": lambda: subprocess.run([sys.executable, "-c", "pass"]),
    "process": lambda: multiprocessing.get_context("spawn").Process(target=print).start(),
    "sleep": lambda: time.sleep(0.01),
}


@pytest.mark.parametrize("act", ACTS.values(), ids=ACTS.keys())
def test_a_unit_test_that_reaches_outside_its_process_fails_by_name(act: Callable[[], object]) -> None:
    with pytest.raises(pytest.fail.Exception, match="move it to tests/service"):
        act()
