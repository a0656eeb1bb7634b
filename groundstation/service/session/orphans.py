"""Which process flies from a run directory (`run_dir/flight.json`: its pid and when it started),
and the retirement of one a crashed station left flying, so that the next station may take the
vehicle over."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

from groundstation.service.session.boundary import FlightProcessError

FLIGHT_FILE = "flight.json"


def _started(pid: int) -> str | None:
    """When process `pid` started (Linux's /proc; None where unknown): a pid and its start time
    name one process, whatever pid reuse does."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return None


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def note_flight_process(run_dir: str | None) -> None:
    """Say in `run_dir` which process flies from it (a pid and when it started)."""
    if run_dir is None:
        return
    Path(run_dir).mkdir(parents=True, exist_ok=True, mode=0o700)
    path = Path(run_dir) / FLIGHT_FILE
    tmp = path.with_suffix(".new")
    tmp.write_text(json.dumps({"pid": os.getpid(), "started": _started(os.getpid())}))
    tmp.replace(path)


def retire_orphan(run_dir: str | None, timeout_s: float = 3.0) -> int | None:
    """Stop the flight process a crashed station left flying from `run_dir`, so that ours may take
    the vehicle over (it goes without disarming: the vehicle floats until we hold it); its pid.
    One whose station still runs is another station's: FlightProcessError, and nothing is touched."""
    if run_dir is None:
        return None
    try:
        d = json.loads((Path(run_dir) / FLIGHT_FILE).read_text())
        pid, started = int(d["pid"]), d["started"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if pid == os.getpid() or started is None or _started(pid) != started:
        return None  # (gone, or another process under a reused pid)
    parent = _parent(pid)
    station = _cmdline(parent) if parent is not None else b""
    if b"serve" in station and (b"beavis-gs" in station or b"groundstation" in station):
        raise FlightProcessError(f"another station (pid {parent}) flies from {run_dir}: stop it, or give this one "
                                 "another --data-dir")
    os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + timeout_s
    while _started(pid) == started and time.monotonic() < deadline:
        time.sleep(0.05)
    if _started(pid) == started:
        os.kill(pid, signal.SIGKILL)
    return pid
