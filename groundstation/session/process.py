"""The flight session in a process of its own, so the web server can never starve the 100 Hz loop.

In one CPython process uvicorn's event loop and the control loop share the GIL and a busy web
server delays ticks by whole milliseconds; here the link, control loop and session run in a child
process (spawned, so no state is inherited), commanded over one pipe and streaming every bus
message back over another in 20 ms batches.

Either process may crash. A flight process that dies is noticed at once (its sentinel), said on
the API's bus, and started again; the new one finds the vehicle (the emulated one outlives it,
link/emulator.py) in the air and holds it. A flight process whose API process died (its pipe
closed without a `close`) flies on: holding, then after STATION_LOST_S the pilot-lost action,
and it leaves when the vehicle is on the ground or a new station retires it (SIGTERM), the
vehicle left flying for that station to find. `run_dir/flight.json` says which process it is.

`FlightApi` is the boundary: what the API may ask of the session, typed, one protocol per part of
the session (commands, readouts, params, world). The session's parts implement them in the child
(`served`), `FlightClient` implements FlightApi in the parent by calling across; the type checker
holds both to it, so a renamed method is an error before anything runs.
"""

from __future__ import annotations

import faulthandler
import gc
import json
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any, Concatenate, ParamSpec, Protocol, TypeVar, cast

from groundstation.config import SessionConfig
from groundstation.mission.energy import EnergyEstimate
from groundstation.mission.model import Mission
from groundstation.session.states import ON_THE_GROUND, CommandRefused
from groundstation.tracking.follow import TrackStart
from protocols.control_lines import Injection, SimTruth
from protocols.scheduling import FLIGHT_PRIORITY, real_time
from protocols.status import FlightSummary, LoopStats, ParamInfo, VehicleSnapshot

BATCH_S = 0.02
BRIDGE_DEPTH = 20_000  # bus messages held for the API process (about 40 s of traffic) before the oldest go
RETRY_S = 2.0  # a vehicle that is not there yet: try again this often (the server keeps serving)
STATION_LOST_S = 10.0  # the API process gone this long: the flight process does the pilot-lost action
FLIGHT_FILE = "flight.json"
RESTART_TIMEOUT_S = 30.0
CALL_TIMEOUT_S = 10.0


P = ParamSpec("P")
R = TypeVar("R")


class CommandsApi(Protocol):
    """The session's commands (`session.commands`)."""

    def arm(self, by: str = "pilot") -> None: ...
    def disarm(self, by: str = "pilot") -> None: ...
    def clear_faults(self, by: str = "pilot") -> None: ...
    def takeoff(self, height_m: float, by: str = "pilot") -> None: ...
    def check_mission(self, mission: Mission) -> EnergyEstimate: ...
    def start_mission(self, mission: Mission, mission_id: str | None = None, override_energy: bool = False,
                      by: str = "pilot") -> EnergyEstimate: ...
    def pause(self, by: str = "pilot") -> None: ...
    def resume(self, by: str = "pilot") -> None: ...
    def skip(self, by: str = "pilot") -> None: ...
    def track(self, request: TrackStart, by: str = "pilot") -> None: ...
    def track_stop(self, by: str = "pilot") -> None: ...
    def return_home(self, by: str = "pilot") -> None: ...
    def land(self, by: str = "pilot") -> None: ...
    def emergency_stop(self, by: str = "pilot") -> None: ...
    def pilot_lost(self, pilot: str, why: str) -> None: ...


class ReadoutsApi(Protocol):
    """The session's read-outs (`session.readouts`)."""

    def status(self) -> VehicleSnapshot: ...
    def flight_summary(self) -> FlightSummary: ...
    def loop_stats(self, window_s: float = 60.0) -> LoopStats: ...


class ParamsApi(Protocol):
    """The vehicle's parameters (`session.params`)."""

    def params(self) -> dict[str, ParamInfo]: ...
    def set_param(self, name: str, value: float) -> float: ...


class WorldApi(Protocol):
    """The emulated world (`session.world`)."""

    def inject(self, what: Injection) -> None: ...
    def truth(self) -> SimTruth: ...


class FlightApi(CommandsApi, ReadoutsApi, ParamsApi, WorldApi, Protocol):
    """What the API process may ask of the flight session (and nothing else): the session's parts'
    methods, by name."""


if TYPE_CHECKING:  # (the child imports it when it runs: the API process never needs the session's code)
    from groundstation.session.session import Session


def served(session: Session) -> dict[str, Callable[..., object]]:
    """Each FlightApi method by name, bound to the session's part that carries it. The assignments
    hold each part to its protocol, so a renamed method is a type error before anything runs."""
    commands: CommandsApi = session.commands
    readouts: ReadoutsApi = session.readouts
    params: ParamsApi = session.params
    world: WorldApi = session.world
    parts: list[tuple[object, type]] = [
        (commands, CommandsApi), (readouts, ReadoutsApi), (params, ParamsApi), (world, WorldApi)]
    return {name: getattr(part, name) for part, api in parts for name in vars(api) if not name.startswith("_")}


class FlightProcessError(RuntimeError):
    """The flight process died or stopped answering."""


class _Bridge:
    """Every bus message, collected in the publishers' threads and sent on in batches; if the API
    process stops reading, the oldest give way and are counted."""

    def __init__(self, out: Connection) -> None:
        self.out = out
        self.pending: deque[tuple[str, Any]] = deque(maxlen=BRIDGE_DEPTH)
        self.dropped = 0
        self.stop = threading.Event()
        self._lock = threading.Lock()

    def collect(self, topic: str, msg: Any) -> None:
        with self._lock:
            if len(self.pending) == BRIDGE_DEPTH:
                self.dropped += 1
            self.pending.append((topic, msg))

    def forward(self) -> None:
        # (It keeps the process's priority: a lower one would hold the GIL while descheduled and
        # the loop would wait behind it, a priority inversion.)
        while not self.stop.wait(BATCH_S):
            with self._lock:
                batch = list(self.pending)
                self.pending.clear()
            if batch:
                try:
                    self.out.send(batch)
                except (OSError, ValueError):
                    return


def _serve(methods: dict[str, Callable[..., object]], cmd: Connection,
           extra: Callable[[LoopStats], LoopStats]) -> bool:
    """Answer calls until the pipe says close (True) or closes (False: the API process is gone);
    `extra` completes the loop's stats with what only this process knows (its scheduling priority,
    the bridge's drops)."""
    while True:
        try:
            method, args, kwargs = cmd.recv()
        except (EOFError, OSError):
            return False
        if method == "close":
            cmd.send(("ok", None))
            return True
        try:
            if method not in methods:
                raise ValueError(f"not a session method: {method}")
            result = methods[method](*args, **kwargs)
            cmd.send(("ok", extra(result) if isinstance(result, LoopStats) else result))
        except CommandRefused as exc:
            cmd.send(("refused", exc.reason, exc.status))
        except Exception as exc:  # noqa: BLE001 - reported to the caller, the flight goes on
            cmd.send(("error", f"{type(exc).__name__}: {exc}"))


def _child(cfg: SessionConfig, cmd: Connection, topics: Connection) -> None:
    priority = real_time(FLIGHT_PRIORITY)  # first, so that cflib's threads inherit it
    from groundstation import log_lines
    from groundstation.bus import Bus
    from groundstation.session.session import Session  # noqa: F811 - (the runtime import of the name typed above)

    faulthandler.register(signal.SIGUSR1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal's Ctrl-C reaches the whole group; the server stops us
    sys.setswitchinterval(0.001)  # a thread holding the GIL hands it to a waiting tick within 1 ms
    bus = Bus()
    session = Session(bus, cfg)
    _note_flight_process(cfg.run_dir)
    bridge = _Bridge(topics)
    bus.on_every(bridge.collect)
    threading.Thread(target=bridge.forward, name="bus-bridge", daemon=True).start()
    log_lines.install(bus, "flight")
    closed = True  # (told to close by the API process; False: it is gone, and the vehicle is left flying)
    try:
        try:
            session.start(timeout_s=10.0, retry_s=RETRY_S)
            cmd.send(("ok", session.readouts.status()))
        except CommandRefused as exc:
            cmd.send(("refused", exc.reason, exc.status))
            # A vehicle found (a station before us left it) is left as it is: it may be in the air.
            closed = session.emulator is None or not session.emulator.adopted
            return
        gc.collect()
        gc.freeze()  # what exists now never needs scanning again: shorter collector pauses in flight
        closed = _serve(served(session), cmd,
                        lambda stats: replace(stats, priority=priority, bridge_dropped=bridge.dropped))
        if not closed:
            _orphaned(session)
    finally:
        bridge.stop.set()
        session.close(leave_flying=not closed)


def _orphaned(session: Session) -> None:
    """The API process is gone: hold on, do the pilot-lost action after STATION_LOST_S, and return
    once the vehicle is on the ground (a new station retires this process sooner, by SIGTERM)."""
    since = time.monotonic()
    acted = False
    while session.state not in ON_THE_GROUND:
        if not acted and time.monotonic() - since >= STATION_LOST_S:
            acted = True
            session.commands.pilot_lost("the ground station", f"its API process has been gone for {STATION_LOST_S:g} s")
        time.sleep(0.1)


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


def _note_flight_process(run_dir: str | None) -> None:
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


class FlightProcess:
    """Handle on the child process: `call` runs a FlightApi method there; `on_batch` receives the
    bus traffic (lists of (topic, message)) in a reader thread. A child that dies is started
    again at once, `on_event` told of both (the API process says it on its bus)."""

    def __init__(self, cfg: SessionConfig, on_batch: Callable[[list[tuple[str, Any]]], None],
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
        self.proc = ctx.Process(target=_child, args=(self.cfg, child_cmd, topics_out), name="beavis-flight",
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
            self._on_event(f"the flight process did not start again ({why}); trying again in {RETRY_S:g} s")
            self._closing.wait(RETRY_S)
        else:
            return
        self._restarting = False
        self._on_event(f"the flight process is back after {time.monotonic() - t0:.1f} s: {status.state}")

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
    """The flight session as the API process sees it: every FlightApi method, run in the child."""

    def __init__(self, proc: FlightProcess) -> None:
        self._p = proc

    def status(self) -> VehicleSnapshot:
        return self._p.call(FlightApi.status)

    def flight_summary(self) -> FlightSummary:
        return self._p.call(FlightApi.flight_summary)

    def loop_stats(self, window_s: float = 60.0) -> LoopStats:
        return self._p.call(FlightApi.loop_stats, window_s)

    def arm(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.arm, by)

    def disarm(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.disarm, by)

    def clear_faults(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.clear_faults, by)

    def takeoff(self, height_m: float, by: str = "pilot") -> None:
        self._p.call(FlightApi.takeoff, height_m, by)

    def check_mission(self, mission: Mission) -> EnergyEstimate:
        return self._p.call(FlightApi.check_mission, mission)

    def start_mission(
        self, mission: Mission, mission_id: str | None = None, override_energy: bool = False, by: str = "pilot"
    ) -> EnergyEstimate:
        return self._p.call(FlightApi.start_mission, mission, mission_id, override_energy, by)

    def pause(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.pause, by)

    def resume(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.resume, by)

    def skip(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.skip, by)

    def track(self, request: TrackStart, by: str = "pilot") -> None:
        self._p.call(FlightApi.track, request, by)

    def track_stop(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.track_stop, by)

    def return_home(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.return_home, by)

    def land(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.land, by)

    def emergency_stop(self, by: str = "pilot") -> None:
        self._p.call(FlightApi.emergency_stop, by)

    def pilot_lost(self, pilot: str, why: str) -> None:
        self._p.call(FlightApi.pilot_lost, pilot, why)

    def params(self) -> dict[str, ParamInfo]:
        return self._p.call(FlightApi.params)

    def set_param(self, name: str, value: float) -> float:
        return self._p.call(FlightApi.set_param, name, value)

    def inject(self, what: Injection) -> None:
        self._p.call(FlightApi.inject, what)

    def truth(self) -> SimTruth:
        return self._p.call(FlightApi.truth)
