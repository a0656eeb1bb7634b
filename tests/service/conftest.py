"""The service tier: a real flight's log shared by the tests that read one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def short_flight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real flight's log, shared read-only: the short two-waypoint mission flown by `fly` on the
    emulated vehicle through the session (copy it before changing anything)."""
    from groundstation.apps.fly import fly
    from groundstation.config import SessionConfig
    from tests.missions import SHORT

    d = tmp_path_factory.mktemp("short-flight")
    (d / "short.json").write_text(json.dumps(SHORT))
    assert fly(str(d / "short.json"), SessionConfig(log_dir=str(d / "logs")))["completed"]
    (path,) = (d / "logs").glob("*-flight.mcap")
    return path
