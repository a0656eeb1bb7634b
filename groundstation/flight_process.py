"""The flight session in a process of its own, so the web server can never starve the 100 Hz loop.

In one CPython process uvicorn's event loop and the control loop share the GIL and a busy web
server delays ticks by whole milliseconds; here the link, control loop and session run in a child
process (spawned, so no state is inherited), commanded over one pipe and streaming every bus
message back over another in 20 ms batches. The child exits when its pipe closes, so it never
outlives the server.
"""

from __future__ import annotations

import faulthandler
import gc
import multiprocessing as mp
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

from groundstation.session import CommandRefused, SessionConfig

# What the API may call on the session (and nothing else).
METHODS = {"status", "arm", "disarm", "clear_faults", "takeoff", "check_mission", "start_mission", "pause", "resume", "skip", "return_home",
           "land", "emergency_stop", "params", "set_param", "inject", "truth", "flight_summary", "loop_stats"}
BATCH_S = 0.02
RETRY_S = 2.0  # a vehicle that is not there yet: try again this often (the server keeps serving)


class FlightProcessError(RuntimeError):
    """The flight process died or stopped answering."""


def _realtime() -> str:
    """Ask the OS to run this process (and every thread it starts later) ahead of ordinary ones:
    on a busy 2-core machine the scheduler, not the GIL, decides when a tick runs. Falls back to a
    higher nice level, or to nothing where neither is permitted; says which it got."""
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))
        return "SCHED_RR 10"
    except (AttributeError, PermissionError, OSError):
        pass
    try:
        os.setpriority(os.PRIO_PROCESS, 0, -10)
        return "nice -10"
    except (AttributeError, PermissionError, OSError):
        return "normal"


def _child(cfg: SessionConfig, cmd, topics) -> None:
    priority = _realtime()  # first, so that cflib's threads inherit it
    from groundstation.bus import Bus
    from groundstation.session import Session

    faulthandler.register(signal.SIGUSR1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal's Ctrl-C reaches the whole group; the server stops us
    sys.setswitchinterval(0.001)  # a thread holding the GIL hands it to a waiting tick within 1 ms
    bus = Bus()
    session = Session(bus, cfg)
    pending: list[tuple[str, Any]] = []
    lock = threading.Lock()
    stop = threading.Event()

    def collect(topic: str, msg: Any) -> None:
        with lock:
            pending.append((topic, msg))

    def forward() -> None:
        nonlocal pending
        # (It keeps the process's priority: a lower one would hold the GIL while descheduled and
        # the loop would wait behind it, a priority inversion.)
        while not stop.wait(BATCH_S):
            with lock:
                batch, pending = pending, []
            if batch:
                try:
                    topics.send(batch)
                except (OSError, ValueError):
                    return

    bus.on_every(collect)
    threading.Thread(target=forward, name="bus-bridge", daemon=True).start()
    try:
        try:
            session.start(timeout_s=10.0, retry_s=RETRY_S)
            cmd.send(("ok", session.status()))
        except CommandRefused as exc:
            cmd.send(("refused", exc.reason, exc.status))
            return
        gc.collect()
        gc.freeze()  # what exists now never needs scanning again: shorter collector pauses in flight
        while True:
            try:
                method, kwargs = cmd.recv()
            except (EOFError, OSError):
                return
            if method == "close":
                cmd.send(("ok", None))
                return
            try:
                if method == "loop_stats":
                    result = {**(session.loop.latency_stats(**kwargs) if session.loop else {}), "priority": priority}
                else:
                    result = getattr(session, method)(**kwargs)
                cmd.send(("ok", result))
            except CommandRefused as exc:
                cmd.send(("refused", exc.reason, exc.status))
            except Exception as exc:  # noqa: BLE001 - reported to the caller, the flight goes on
                cmd.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        stop.set()
        session.close()


class FlightProcess:
    """Handle on the child process: `call` runs a session method there; `on_batch` receives the
    bus traffic (lists of (topic, message)) in a reader thread."""

    def __init__(self, cfg: SessionConfig, on_batch: Callable[[list], None], start_timeout_s: float = 60.0) -> None:
        ctx = mp.get_context("spawn")
        self._cmd, child_cmd = ctx.Pipe()
        topics_in, topics_out = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=_child, args=(cfg, child_cmd, topics_out), name="beavis-flight", daemon=True)
        self.proc.start()
        child_cmd.close()
        topics_out.close()
        self._topics = topics_in
        self._lock = threading.Lock()
        self._on_batch = on_batch
        self._reader = threading.Thread(target=self._read, name="bus-bridge-reader", daemon=True)
        self._reader.start()
        self.initial_status = self._reply(start_timeout_s)

    def _read(self) -> None:
        while True:
            try:
                batch = self._topics.recv()
            except (EOFError, OSError):
                return
            self._on_batch(batch)

    def _reply(self, timeout_s: float) -> Any:
        if not self._cmd.poll(timeout_s):
            raise FlightProcessError(f"the flight process did not answer within {timeout_s} s")
        try:
            reply = self._cmd.recv()
        except (EOFError, OSError):
            raise FlightProcessError(f"the flight process has exited ({self.proc.exitcode})") from None
        if reply[0] == "refused":
            raise CommandRefused(reply[1], reply[2])
        if reply[0] == "error":
            raise FlightProcessError(reply[1])
        return reply[1]

    def call(self, method: str, timeout_s: float = 10.0, **kwargs: Any) -> Any:
        if method not in METHODS:
            raise ValueError(f"not a session method: {method}")
        with self._lock:
            if not self.proc.is_alive():
                raise FlightProcessError(f"the flight process has exited ({self.proc.exitcode})")
            try:
                self._cmd.send((method, kwargs))
            except (OSError, ValueError):
                raise FlightProcessError("the flight process is gone") from None
            return self._reply(timeout_s)

    def close(self) -> None:
        with self._lock:
            try:
                self._cmd.send(("close", {}))
                self._cmd.poll(10.0)
            except (OSError, ValueError):
                pass
            self._cmd.close()
        self.proc.join(timeout=10.0)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=5.0)
        self._reader.join(timeout=2.0)
        self._topics.close()
