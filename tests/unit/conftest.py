"""The unit tier's rule, enforced: a test here opens no socket, starts no process or subprocess
and never sleeps, so that the tier runs in well under a minute and never waits on the machine.
A test that needs any of them belongs in tests/service."""

from __future__ import annotations

import multiprocessing.process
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


def _refusal(what: str) -> Callable[..., NoReturn]:
    def refuse(*_args: object, **_kwargs: object) -> NoReturn:
        pytest.fail(f"a unit test {what}: move it to tests/service (tests/unit/conftest.py)", pytrace=True)

    return refuse


@pytest.fixture(autouse=True)
def _in_process_only(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    for owner, name, what in FORBIDDEN:
        monkeypatch.setattr(owner, name, _refusal(what))
    yield
