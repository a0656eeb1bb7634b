"""Where a campaign flies (groundstation/programs/lockstep/engine.py), through the command line:
the same seed gives the same JSON on one worker, two and a local Ray; a worker killed mid-campaign
costs only its chunks, flown again; a Ray address that does not answer is named before anything
flies."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tests.waiting import eventually

FAULTS = ("campaign", "faults", "--n", "40", "--seed", "3", "--quiet")


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    return {**env, **extra}


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "groundstation", *args], capture_output=True, text=True,
                          timeout=120, env=env or _env())


def _figures(out: subprocess.CompletedProcess) -> dict[str, Any]:
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout)
    for where in ("wall_s", "engine", "retried"):  # (how it ran, not what it found)
        result.pop(where, None)
    return result


def test_the_same_seed_gives_the_same_json_on_one_worker_two_and_ray() -> None:
    one = _figures(_cli(*FAULTS, "--workers", "1"))
    assert one["detectors"]["beavis"]["fault_flights"] == 40
    assert _figures(_cli(*FAULTS, "--workers", "2")) == one
    on_ray = _cli(*FAULTS, "--engine", "ray")
    assert json.loads(on_ray.stdout)["engine"] == "ray"
    assert _figures(on_ray) == one


def _pool_workers(parent: int) -> list[int]:
    """The campaign's pool processes (spawned children, not multiprocessing's resource tracker)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmd = (stat.parent / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == parent and b"spawn_main" in cmd:
            found.append(int(stat.parent.name))
    return found


def _killed_mid_run(args: tuple[str, ...], busy: Callable[[int], list[int]], what: str
                    ) -> subprocess.CompletedProcess:
    """The campaign run with one of its workers (the first `busy(campaign pid)` names) SIGKILLed."""
    proc = subprocess.Popen([sys.executable, "-m", "groundstation", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    try:
        deadline = time.monotonic() + 60.0
        while not (workers := busy(proc.pid)):
            assert time.monotonic() < deadline and proc.poll() is None, f"no {what} started"
            time.sleep(0.05)
        os.kill(workers[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
        proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def test_a_worker_killed_mid_campaign_has_its_chunks_flown_again_and_the_json_is_the_same() -> None:
    killed = _killed_mid_run((*FAULTS, "--workers", "2"), _pool_workers, "pool worker")
    assert json.loads(killed.stdout)["retried"], "no chunk was flown again"
    assert _figures(killed) == _figures(_cli(*FAULTS, "--workers", "2"))


def _ray_tasks_running() -> list[int]:
    """Ray workers running one of the campaign's tasks (Ray names a busy worker after its function)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if cmdline.read_bytes().startswith(b"ray::_call"):
                found.append(int(cmdline.parent.name))
        except (OSError, ValueError):
            continue
    return found


def test_a_ray_worker_killed_mid_task_has_its_task_flown_again_and_the_json_is_the_same() -> None:
    killed = _killed_mid_run((*FAULTS, "--engine", "ray"), lambda _campaign: _ray_tasks_running(), "Ray task")
    assert json.loads(killed.stdout)["engine"] == "ray"
    assert _figures(killed) == _figures(_cli(*FAULTS, "--workers", "1"))


def test_a_ray_address_that_does_not_answer_is_named_and_nothing_flies() -> None:
    with socket.socket() as s:  # a port on loopback that nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = _cli(*FAULTS, "--engine", "ray", env=_env(RAY_ADDRESS=f"127.0.0.1:{port}"))
    assert out.returncode == 1 and out.stdout == ""
    assert f"Ray at 127.0.0.1:{port} did not answer" in out.stderr and "nothing was flown" in out.stderr


def test_a_campaign_stopped_takes_its_workers_with_it() -> None:
    proc = subprocess.Popen([sys.executable, "-m", "groundstation", "campaign", "faults", "--n", "3000", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env())
    workers: list[int] = []
    try:
        eventually(lambda: len(_pool_workers(proc.pid)) > 0, 60, "a pool worker")
        workers = _pool_workers(proc.pid)
        proc.terminate()
        proc.wait(timeout=30)
        eventually(lambda: not any(Path(f"/proc/{w}").exists() for w in workers), 10, "the workers gone")
    finally:
        proc.kill()
        proc.wait()
        for w in workers:  # (a failed run leaves nothing flying either)
            with contextlib.suppress(ProcessLookupError):
                os.kill(w, signal.SIGKILL)
