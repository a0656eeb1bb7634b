"""A crashed part of the station, for real (kill -9) in flight: the flight process comes back and
finds the vehicle in the air; with the API process gone the flight process flies on and a new
`serve` takes the vehicle over; the emulated vehicle outlives both, as a real one would."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from groundstation.adapters.recorder.check import verify
from groundstation.service.session.child import STATION_LOST_S
from protocols.control_lines import SimTruth
from tests.stations import Pilot, descendants, follow, is_event, served
from tests.waiting import eventually

pytestmark = pytest.mark.timeout(180)


def _truth(run_dir: Path) -> SimTruth:
    """The emulated vehicle's truth from its own control socket (the station may be down)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(5.0)
        s.connect(str(run_dir / "vehicle.sock"))
        s.sendall(b"truth\n")
        buf = b""
        while b"\n" not in buf:
            buf += s.recv(4096)
    return SimTruth.decode(buf.decode().split("\n", 1)[0])


def _driven(run_dir: Path, within_s: float = 3.0) -> None:
    """The motors run within `within_s` (a holding controller corrects all the time; a vehicle
    nobody commands has its motors stopped by the watchdog)."""
    eventually(lambda: any(_truth(run_dir).pwm), within_s, "the motors running", every_s=0.05)


def _processes(pid: int) -> tuple[int, int]:
    """(the flight process, the emulated vehicle) below `pid` (0 for one not there)."""
    flight = emulator = 0
    for kid in descendants(pid):
        try:
            cmd = Path(f"/proc/{kid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"firmware_bridge" in cmd:
            emulator = kid
        elif b"multiprocessing.spawn" in cmd and b"resource_tracker" not in cmd:
            flight = kid
    return flight, emulator


def _airborne(url: str) -> Pilot:
    pilot = Pilot(url, "alice")
    pilot.wait_calibrated()
    pilot.ok("POST", "/commands/arm")
    pilot.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
    eventually(lambda: pilot.status()["position_m"][2] >= 0.8, 20, "climbed", every_s=0.2)
    return pilot


def _gone(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _back(m: dict) -> bool:
    return is_event(m, kind="station") and "is back after" in m["data"]["reason"]


def test_a_flight_process_killed_in_flight_comes_back_holding(tmp_path) -> None:
    run = tmp_path / "data" / "run"
    with served(tmp_path) as (url, proc):
        pilot = _airborne(url)
        flight, emulator = _processes(proc.pid)
        assert flight and emulator
        with pilot.stream("/session/event", rate_hz=20) as events:
            os.kill(flight, signal.SIGKILL)
            t0 = time.monotonic()
            follow(events, lambda m: is_event(m, kind="station") and "flight process died" in m["data"]["reason"], 2)
            assert time.monotonic() - t0 < 0.5
            time.sleep(0.5)
            assert _truth(run).pwm == (0, 0, 0, 0)  # the vehicle's watchdog stopped the motors: it floats
            seen = follow(events, lambda m: is_event(m, to_state="holding")
                          and "found the vehicle in the air" in m["data"]["reason"], 5)
            assert time.monotonic() - t0 < 5.0
            if not any(_back(m) for m in seen):  # (said by the API process: it may come before or after)
                follow(events, _back, 5)
        new_flight, _ = _processes(proc.pid)
        assert new_flight not in (0, flight) and not _gone(emulator)  # the same vehicle outlived the crash
        status = pilot.status()
        assert status["state"] == "holding"
        truth = _truth(run)
        assert truth.armed and truth.position_m[2] > 0.4  # held, never re-armed by itself
        _driven(run)
        assert pilot.ok("POST", "/commands/land")["state"] == "landing"  # the lease was kept
        eventually(lambda: pilot.status()["state"] == "landed", 40, "landed", every_s=0.2)
    (flight_log,) = (tmp_path / "logs").glob("*-flight.mcap")
    assert verify(flight_log).messages > 0  # the interrupted flight's log, whole and finished


def test_with_the_api_process_killed_the_vehicle_flies_on_and_a_new_station_takes_it(tmp_path) -> None:
    run = tmp_path / "data" / "run"
    with served(tmp_path) as (url, proc):
        _airborne(url)
        flight, emulator = _processes(proc.pid)
        assert flight and emulator
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        time.sleep(1.5)
        assert not _gone(flight), "the flight process went with the API process"
        truth = _truth(run)
        assert truth.armed and truth.position_m[2] > 0.5  # still flown, holding
        _driven(run)
        with served(tmp_path) as (url2, _):
            assert "unfinished" in (tmp_path / "serve.stderr").read_text()  # the new station names the log
            pilot = Pilot(url2, "bob")
            st = pilot.status()
            assert st["state"] == "holding" and st["link"]["connected"], st["state"]
            assert _gone(flight) and not _gone(emulator)  # the old flight process retired, the vehicle kept
            events = pilot.ok("GET", "/events")
            assert any("retired the flight process" in e["reason"] for e in events)
            assert any("found the vehicle in the air" in e["reason"] for e in events)
            pilot.ok("POST", "/commands/land")
            eventually(lambda: pilot.status()["state"] == "landed", 40, "landed", every_s=0.2)
        assert _gone(emulator)  # a station that stops normally powers its vehicle off


def test_a_second_station_on_the_same_data_directory_is_refused_and_touches_nothing(tmp_path) -> None:
    with served(tmp_path) as (url, proc):
        flight, emulator = _processes(proc.pid)
        r = subprocess.run([sys.executable, "-m", "groundstation", "serve", "--port", "0", "--data-dir",
                            str(tmp_path / "data"), "--log-dir", str(tmp_path / "logs2")],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode != 0 and "another station" in r.stderr and "--data-dir" in r.stderr, r.stderr[-2000:]
        assert _processes(proc.pid) == (flight, emulator)  # the first station's own, untouched
        assert Pilot(url).status()["link"]["connected"]


def test_with_the_api_process_gone_the_flight_process_does_the_pilot_lost_action(tmp_path) -> None:
    run = tmp_path / "data" / "run"
    with served(tmp_path, "--pilot-lost", "land") as (url, proc):
        _airborne(url)
        flight, emulator = _processes(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        time.sleep(STATION_LOST_S - 2.0)
        assert _truth(run).position_m[2] > 0.5  # holding meanwhile
        _driven(run)
        eventually(lambda: _gone(flight), 45, "the pilot-lost landing, then the flight process leaving",
                   every_s=0.2)  # (it lands, disarms, and leaves, the vehicle on the floor)
        truth = _truth(run)
        assert not truth.armed and truth.position_m[2] < 0.15 and truth.pwm == (0, 0, 0, 0)
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:  # (no station left to power it off)
            s.connect(str(run / "vehicle.sock"))
            s.sendall(b"quit\n")
        eventually(lambda: _gone(emulator), 10, "the vehicle powered off")
