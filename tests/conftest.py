"""The suite's three tiers, one directory each: `tests/unit` (in-process, no sockets,
subprocesses or sleeps: `make fast`), `tests/service` (the real link, `serve`, subprocesses and
flights in real time) and `tests/browser` (Chromium, one at a time). Each test is marked with its
tier's name, so `-m unit` and the like select by tier too. The fixtures here are shared by the
tiers: `rng`, and `short_flight`, a real flight's log for the service and browser tiers."""

from __future__ import annotations

import fcntl
import json
from pathlib import Path

import numpy as np
import pytest

TIERS = ("unit", "service", "browser")
HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        tier = item.path.resolve().relative_to(HERE).parts[0]
        if tier in TIERS:
            item.add_marker(tier)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def short_flight(tmp_path_factory: pytest.TempPathFactory, worker_id: str) -> Path:
    """A real flight's log, shared read-only: the short two-waypoint mission flown by `fly` on the
    emulated vehicle through the session (copy it before changing anything). Flown once a run:
    the workers of one `pytest -n` run share it (the first to ask flies it, under a lock)."""
    from groundstation.core.config import SessionConfig
    from groundstation.programs.apps.fly import fly
    from tests.missions import SHORT

    base = tmp_path_factory.getbasetemp()
    d = (base if worker_id == "master" else base.parent) / "short-flight"
    with open(d.parent / "short-flight.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not d.exists():  # (flown aside and renamed: a failed flight leaves no half a log to share)
            part = d.with_name(f"short-flight-{worker_id}")
            (part / "logs").mkdir(parents=True)
            (part / "short.json").write_text(json.dumps(SHORT))
            assert fly(str(part / "short.json"), SessionConfig(log_dir=str(part / "logs")))["completed"]
            part.rename(d)
    (path,) = (d / "logs").glob("*-flight.mcap")
    return path
