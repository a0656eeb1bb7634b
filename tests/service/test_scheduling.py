"""Who runs first on a short machine (protocols/scheduling.py), as the processes of a real `serve`
and `sitl` hold it: the flight process in the real-time class, the emulated vehicle at a raised
nice level, the camera's renderer ordinary."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from protocols.scheduling import FLIGHT_PRIORITY, VEHICLE_NICE
from tests.stations import descendants, served, sitl

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="the real-time classes need root (CI runs as root)")


def _cmdline(pid: int) -> str:
    return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()


def _parent(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def _class(pid: int) -> tuple[int, int, int]:
    return os.sched_getscheduler(pid), os.sched_getparam(pid).sched_priority, os.getpriority(os.PRIO_PROCESS, pid)


def test_the_flight_process_runs_ahead_of_the_vehicle_and_the_vehicle_ahead_of_the_rest(tmp_path: Path) -> None:
    with served(tmp_path) as (_url, proc):
        kids = {pid: _cmdline(pid) for pid in descendants(proc.pid)}
        (vehicle,) = [pid for pid, cmd in kids.items() if "-m firmware_bridge" in cmd]
        (flight,) = [pid for pid, cmd in kids.items() if "spawn_main" in cmd and _parent(pid) == proc.pid]
        assert _class(flight)[:2] == (os.SCHED_RR, FLIGHT_PRIORITY)
        assert _class(vehicle) == (os.SCHED_OTHER, 0, VEHICLE_NICE)
        assert _class(proc.pid) == (os.SCHED_OTHER, 0, 0)  # (the API process, the UI's: ordinary)


def test_the_vehicles_camera_renderer_is_an_ordinary_process() -> None:
    with sitl("--camera-port", "0", uris=2) as v:
        (deck,) = [pid for pid in descendants(v.proc.pid) if "spawn_main" in _cmdline(pid)]
        assert _class(v.proc.pid) == (os.SCHED_OTHER, 0, VEHICLE_NICE)
        assert _class(deck) == (os.SCHED_OTHER, 0, 0)
