"""The flight session in a process of its own, so the web server can never starve the 100 Hz loop.

In one CPython process uvicorn's event loop and the control loop share the GIL and a busy web
server delays ticks by whole milliseconds; here the link, control loop and session run in a child
process (spawned, so no state is inherited, `session/child.py`), commanded over one pipe and
streaming every bus message back over another.

Either process may crash. A flight process that dies is noticed at once (its sentinel), said on
the API's bus, and started again; the new one finds the vehicle (the emulated one outlives it,
link/emulator.py) in the air and holds it. A flight process whose API process died flies on
(`child`) until the vehicle is on the ground or a new station retires it (`orphans`).
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any, Concatenate, ParamSpec, TypeVar, cast

from groundstation.core.config import SessionConfig
from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.mission.model import Mission
from groundstation.core.state_table import CommandRefused
from groundstation.service.session import child
from groundstation.service.session.boundary import FlightApi, FlightProcessError
from groundstation.service.session.orphans import retire_orphan
from protocols.control_lines import Injection, SimTruth
from protocols.messages import Message
from protocols.status import FlightSummary, LoopStats, ParamInfo, VehicleSnapshot

RESTART_TIMEOUT_S = 30.0
CALL_TIMEOUT_S = 10.0

P = ParamSpec("P")
R = TypeVar("R")


class FlightProcess:
    """Handle on the child process: `call` runs a FlightApi method there; `on_batch` receives the
    bus traffic (lists of (topic, message)) in a reader thread. A child that dies is started
    again at once, `on_event` told of both (the API process says it on its bus)."""

    def __init__(self, cfg: SessionConfig, on_batch: Callable[[list[tuple[str, Message]]], None],
                 start_timeout_s: float = 60.0, on_event: Callable[[str], None] | None = None) -> None:
        self.cfg = cfg
        self._on_batch = on_batch
        self._on_event = on_event or (lambda _why: None)
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._restarting = False
        retired = retire_orphan(cfg.run_dir)
        if retired is not None:
            self._on_event(f"retired the flight process {retired} a crashed station left flying: "
                           "taking the vehicle over")
        self._spawn()
        self.initial_status: VehicleSnapshot = self._reply(start_timeout_s)
        threading.Thread(target=self._watch, name="flight-watch", daemon=True).start()

    def _spawn(self) -> None:
        ctx = mp.get_context("spawn")
        self._cmd, child_cmd = ctx.Pipe()
        topics_in, topics_out = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=child.main, args=(self.cfg, child_cmd, topics_out), name="beavis-flight",
                                daemon=True)
        self.proc.start()
        child_cmd.close()
        topics_out.close()
        self._topics = topics_in
        self._reader = threading.Thread(target=self._read, args=(topics_in,), name="bus-bridge-reader", daemon=True)
        self._reader.start()

    def _read(self, topics: Connection) -> None:
        while True:
            try:
                batch = topics.recv()
            except (EOFError, OSError):
                return
            self._on_batch(batch)

    def _watch(self) -> None:
        """Wait on the child; one that dies while we are not closing is started again."""
        while True:
            self.proc.join()
            if self._closing.is_set():
                return
            self._restart()

    def _restart(self) -> None:
        t0 = time.monotonic()
        self._restarting = True
        self._on_event(f"the flight process died ({_how(self.proc.exitcode)}): starting it again; the vehicle's "
                       "watchdog stops its motors and it floats meanwhile")
        while not self._closing.is_set():
            with self._lock:
                self._cmd.close()
                self._topics.close()
                try:
                    self._spawn()
                    status = self._reply(RESTART_TIMEOUT_S)
                    break
                except (FlightProcessError, CommandRefused) as exc:
                    self.proc.kill()
                    self.proc.join()
                    why = getattr(exc, "reason", exc)
            self._on_event(f"the flight process did not start again ({why}); trying again in {child.RETRY_S:g} s")
            self._closing.wait(child.RETRY_S)
        else:
            return
        self._restarting = False
        self._on_event(f"the flight process is back after {time.monotonic() - t0:.1f} s: {status.state}")

    def _reply(self, timeout_s: float) -> Any:  # (Any: whatever the method called returned, unpickled)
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

    def call(self, method: Callable[Concatenate[FlightApi, P], R], *args: P.args, **kwargs: P.kwargs) -> R:
        """Run FlightApi `method` (e.g. FlightApi.arm) in the flight process with these arguments,
        typed as the method is."""
        if self._restarting:
            raise FlightProcessError("the flight process is starting again after a crash; try again in a moment")
        with self._lock:
            if not self.proc.is_alive():
                raise FlightProcessError(f"the flight process has exited ({self.proc.exitcode})")
            try:
                self._cmd.send((method.__name__, args, kwargs))
            except (OSError, ValueError):
                raise FlightProcessError("the flight process is gone") from None
            # (what comes back is what `method` returned in the child, unpickled)
            return cast(R, self._reply(CALL_TIMEOUT_S))

    def close(self) -> None:
        self._closing.set()
        with self._lock:
            try:
                self._cmd.send(("close", (), {}))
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


def _how(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        return f"killed by {signal.Signals(-exitcode).name}"
    return f"exit code {exitcode}"


class FlightClient:
    """The flight session as the API process sees it: every FlightApi method, run in the flight process."""

    def __init__(self, proc: FlightProcess) -> None:
        self._p = proc

    def command(self, /, name: str, by: str = "pilot", **args: object) -> object:
        return self._p.call(FlightApi.command, name, by, **args)

    def check_mission(self, mission: Mission) -> EnergyEstimate:
        return self._p.call(FlightApi.check_mission, mission)

    def pilot_lost(self, pilot: str, why: str) -> None:
        self._p.call(FlightApi.pilot_lost, pilot, why)

    def status(self) -> VehicleSnapshot:
        return self._p.call(FlightApi.status)

    def flight_summary(self) -> FlightSummary:
        return self._p.call(FlightApi.flight_summary)

    def loop_stats(self, window_s: float = 60.0) -> LoopStats:
        return self._p.call(FlightApi.loop_stats, window_s)

    def params(self) -> dict[str, ParamInfo]:
        return self._p.call(FlightApi.params)

    def set_param(self, name: str, value: float) -> float:
        return self._p.call(FlightApi.set_param, name, value)

    def inject(self, what: Injection) -> None:
        self._p.call(FlightApi.inject, what)

    def truth(self) -> SimTruth:
        return self._p.call(FlightApi.truth)
