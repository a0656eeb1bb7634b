"""Shared helpers: short lockstep flights of the real plant against the real flight core."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from firmware_bridge.plant import Plant
from groundstation.flight.core import FlightCore
from groundstation.sim.harness import lockstep
from groundstation.sim.scenario import take_off_at


@pytest.fixture(scope="session")
def short_flight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real flight's log, shared read-only: the short two-waypoint mission flown by `fly` on the
    emulated vehicle through the session (copy it before changing anything)."""
    from groundstation.apps.fly import fly
    from groundstation.config import SessionConfig
    from tests.test_session import SHORT

    d = tmp_path_factory.mktemp("short-flight")
    (d / "short.json").write_text(json.dumps(SHORT))
    assert fly(str(d / "short.json"), SessionConfig(log_dir=str(d / "logs")))["completed"]
    (path,) = (d / "logs").glob("*-flight.mcap")
    return path


def hover_flight(plant: Plant, core: FlightCore, duration_s: float, height_m: float = 1.5,
                 each: Callable[[float, Plant, FlightCore], None] | None = None) -> None:
    """Calibrate on the floor, take off to height_m and hold, calling `each` every tick."""

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, height_m)
        if each is not None:
            each(t, p, c)

    lockstep(plant, core, duration_s, hook)


def connect_cflib(uri: str, cache: str):
    """Stock cflib to `uri` until fully_connected, with the timeout cflib lacks (it would wait for
    ever on a silent peer)."""
    import threading

    import cflib.crtp
    from cflib.crazyflie import Crazyflie

    cflib.crtp.init_drivers(enable_serial_driver=True)
    cf = Crazyflie(rw_cache=cache)
    ready = threading.Event()
    cf.fully_connected.add_callback(lambda _uri: ready.set())
    cf.open_link(uri)
    if not ready.wait(10.0):
        cf.close_link()
        pytest.fail(f"no fully_connected from {uri} within 10 s")
    return cf


def status_reply(replies: list[bytes], timeout_s: float = 3.0):
    """The first VehicleStatus among the app-channel packets `replies` gathers, waiting up to
    timeout_s (None if none came): the thermal camera's chunks share the channel and may come first."""
    import time

    from protocols import appchannel

    deadline = time.monotonic() + timeout_s
    while True:
        statuses = [m for m in map(appchannel.decode, list(replies)) if isinstance(m, appchannel.VehicleStatus)]
        if statuses or time.monotonic() > deadline:
            return statuses[0] if statuses else None
        time.sleep(0.02)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
