"""A real `beavis-gs serve` (uvicorn, flight process, emulated vehicle over UDP) for the service
tests, on a free loopback port, stopped with SIGTERM and checked to leave no process behind."""

from __future__ import annotations

import json
import math
import os
import re
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

import httpx
import pytest
from websockets.sync.client import connect

from groundstation.programs.children import dies_with_parent
from tests.waiting import eventually

# A script's POST without a JSON body says it is no form (api/guard.py refuses what a form could send).
SCRIPT = {"X-Requested-With": "beavis-gs-tests"}


class Sitl:
    """`beavis-gs sitl` as a child process on a free port: the URIs it printed, and its control stdin."""

    def __init__(self, *args: str, uris: int = 1) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "groundstation", "sitl", "--udp-port", "0", *args],
                                     stdout=subprocess.PIPE, stdin=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None and self.proc.stdin is not None
        self._stdin = self.proc.stdin
        self.uris = [self.proc.stdout.readline().strip() for _ in range(uris)]
        self.uri = self.uris[0]

    def send(self, line: str) -> None:
        """A control line (protocols/control_lines.py), e.g. "loss 0.1"."""
        self._stdin.write(line + "\n")
        self._stdin.flush()

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=5)


@contextmanager
def sitl(*args: str, uris: int = 1) -> Iterator[Sitl]:
    """A running emulated vehicle, stopped and reaped afterwards."""
    vehicle = Sitl(*args, uris=uris)
    try:
        yield vehicle
    finally:
        vehicle.stop()


def descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = []
        try:  # (every thread's: a child started from a worker thread is listed under that thread)
            for task in Path(f"/proc/{p}/task").iterdir():
                kids += (task / "children").read_text().split()
        except OSError:
            continue
        for k in map(int, kids):
            out.add(k)
            todo.append(k)
    return out




@contextmanager
def served(tmp_path: Path, *args: str, token: str | None = None, stop: int = signal.SIGTERM,
           link_timeout_s: float | None = None, file_size_limit: int | None = None, shadows: bool = False):
    """Yields (base_url, process). On exit: `stop` (SIGTERM), and every child must be gone.
    link_timeout_s: the link timeout the test sets (None: the service's own, as users run it).
    file_size_limit: no file the service writes may grow past this many bytes (RLIMIT_FSIZE, the
    signal ignored: a write fails as on a full disk)."""
    # (--no-shadows: half of a software-rendered frame, which the browser tests' pages then do not
    # take from the station under test; tests/test_view.py checks both ways.)
    # (the emulated front camera only where a test asks for it: its renderer and detector take a
    # core's third that the other tests on 2 cores would miss)
    camera = () if any(a.startswith(("--sim-camera", "--camera")) for a in args) else ("--sim-camera", "off")
    cmd = [sys.executable, "-m", "groundstation", "serve", "--port", "0", "--data-dir", str(tmp_path / "data"),
           "--log-dir", str(tmp_path / "logs"), *args, *camera, *(() if shadows else ("--no-shadows",))]
    if link_timeout_s is not None:
        cmd += ["--link-timeout-s", str(link_timeout_s)]
    if token:
        cmd += ["--token", token]
    err_path = tmp_path / "serve.stderr"
    err = open(err_path, "w")  # a file, not a pipe nobody reads: a full pipe would block the server
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=err,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        start_new_session=True,
        preexec_fn=partial(_child_of_the_test, file_size_limit),
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        m = re.search(r"(https?)://127\.0\.0\.1:(\d+)/", line)
        assert m, f"serve printed {line!r}; stderr: {err_path.read_text()[-3000:]}"
        kids = descendants(proc.pid)
        yield f"{m.group(1)}://127.0.0.1:{m.group(2)}", proc
    finally:
        kids = descendants(proc.pid) | (kids if "kids" in locals() else set())
        if stop == signal.SIGINT:  # as a terminal's Ctrl-C: to the whole process group
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(stop)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            for pid in [proc.pid, *kids]:  # every thread's stack into the stderr file (faulthandler)
                try:
                    os.kill(pid, signal.SIGUSR1)
                except OSError:
                    pass
            time.sleep(1.0)
            proc.kill()
            proc.wait()
            raise AssertionError(
                "serve did not stop within 20 s of SIGTERM:\n" + err_path.read_text()[-6000:]
            ) from None
        finally:
            if proc.stdout is not None:
                proc.stdout.close()
            err.close()
        deadline = time.monotonic() + 5
        while (
            any(Path(f"/proc/{k}").exists() and "zombie" not in _status(k) for k in kids)
            and time.monotonic() < deadline
        ):
            time.sleep(0.1)
        left = [k for k in kids if Path(f"/proc/{k}").exists() and "zombie" not in _status(k)]
        assert not left, f"processes left behind: {left}"


def listening(pid: int) -> list[tuple[str, int, str]]:
    """Every socket that `pid` and its descendants listen on: (tcp or udp, port, the process's
    command line). UDP counts when it is bound but connected to no peer (it takes anyone's datagrams)."""
    owners: dict[str, str] = {}
    for p in {pid, *descendants(pid)}:
        try:
            cmdline = Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            for fd in Path(f"/proc/{p}/fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    owners[target[8:-1]] = cmdline
        except OSError:
            continue
    found = []
    for proto, table, state in (("tcp", "tcp", "0A"), ("tcp", "tcp6", "0A"), ("udp", "udp", "07"),
                                ("udp", "udp6", "07")):
        for row in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            cols = row.split()
            if cols[3] == state and cols[9] in owners and (proto == "tcp" or cols[2].endswith(":0000")):
                found.append((proto, int(cols[1].rsplit(":", 1)[1], 16), owners[cols[9]]))
    return found


def _child_of_the_test(file_size_limit: int | None) -> None:
    """In the service's process before it runs: it gets SIGTERM (and stops as Ctrl-C stops it,
    taking its flight process and vehicle along) if the test's process dies, so a run that is
    killed leaves no station behind; and, if asked, no file it writes grows past the limit."""
    dies_with_parent()
    if file_size_limit is not None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit, file_size_limit))


def _status(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return "zombie"


class Pilot:
    """An HTTP client holding the pilot lease."""

    def __init__(self, url: str, name: str = "tester", token: str | None = None, vehicle: str | None = None) -> None:
        """`vehicle`: that one of a fleet's, through its own routes (/api/v1/vehicles/ID/...)."""
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.api = "/api/v1" + ("" if vehicle is None else f"/vehicles/{vehicle}")
        self.http = httpx.Client(base_url=url + self.api, headers=headers, timeout=15.0)
        self.url = url
        self.token = token
        r = self.http.post("/lease", json={"pilot": name})
        assert r.status_code == 200, r.text
        self.http.headers["X-Lease-Id"] = r.json()["lease_id"]

    def ok(self, method: str, path: str, **kw) -> dict:
        r = self.http.request(method, path, **kw)
        assert r.status_code < 300, f"{method} {path}: {r.status_code} {r.text}"
        return r.json() if r.content else {}

    def status(self) -> dict:
        return self.ok("GET", "/vehicle")

    def wait_calibrated(self, timeout_s: float = 15.0) -> None:
        eventually(lambda: self.status()["calibrated"], timeout_s, "calibrated at rest on the floor")

    def upload(self, mission: dict) -> str:
        return self.ok("POST", "/missions", json=mission)["id"]

    def ready(self, mission: dict) -> str:
        """Upload the mission, wait for the calibration at rest, arm; the mission's id."""
        mid = self.upload(mission)
        self.wait_calibrated()
        self.ok("POST", "/commands/arm")
        return mid

    def truth(self) -> dict:
        return self.ok("GET", "/sim/truth")

    def stream(self, topics: str, rate_hz: float = 10.0):
        ws_url = self.url.replace("http://", "ws://") + f"{self.api}/ws?topics={topics}&rate_hz={rate_hz}"
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else None
        return connect(ws_url, additional_headers=headers, open_timeout=10)


def answer_of(r: httpx.Response, timeout_s: float = 120.0) -> httpx.Response:
    """A log request's answer: `r` itself, or, where the work took long enough to be a job (202),
    the job's result once it is done (api/jobs.py)."""
    if r.status_code != 202:
        return r
    job, base = r.json(), str(r.url).split("/api/v1/")[0]
    headers = {k: v for k, v in r.request.headers.items() if k.lower() in ("authorization", "cookie")}
    deadline = time.monotonic() + timeout_s
    while job["state"] in ("waiting", "running"):
        assert time.monotonic() < deadline, f"{job['what']} not done within {timeout_s} s"
        time.sleep(0.2)
        job = httpx.get(base + job["status_url"], headers=headers).json()
    return httpx.get(base + job["result_url"], headers=headers, timeout=30.0)


def follow(ws, until, timeout_s: float, on_message=None) -> list[dict]:
    """Read the stream until `until(msg)` is true; every message seen."""
    seen: list[dict[str, Any]] = []
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        assert left > 0, (
            f"timed out; last events: {[m['data'].get('reason') for m in seen if m['topic'] == '/session/event'][-8:]}"
        )
        try:
            msg = json.loads(ws.recv(timeout=left))
        except TimeoutError:
            continue
        seen.append(msg)
        if on_message is not None:
            on_message(msg)
        if until(msg):
            return seen


def is_event(msg: dict, **want) -> bool:
    return msg["topic"] == "/session/event" and all(msg["data"].get(k) == v for k, v in want.items())


def dist_xy(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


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
    """The first StatusReply among the app-channel packets `replies` gathers, waiting up to
    timeout_s: the thermal camera's chunks share the channel and may come first."""
    from protocols import appchannel

    def statuses() -> list[appchannel.StatusReply]:
        return [m for m in map(appchannel.decode, list(replies)) if isinstance(m, appchannel.StatusReply)]

    eventually(lambda: bool(statuses()), timeout_s, "a StatusReply", 0.02)
    return statuses()[0]


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    """`beavis-gs ARGS...` in a subprocess, its output captured."""
    return subprocess.run([sys.executable, "-m", "groundstation", *args], capture_output=True, text=True,
                          timeout=120)
