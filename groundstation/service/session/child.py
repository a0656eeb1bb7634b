"""The flight process's own side: the session built and started, the bus's every message sent to
the API process in 20 ms batches, the API process's calls answered, and, when the API process is
gone (its pipe closed without a `close`), the flight flown on: holding, then after STATION_LOST_S
the pilot-lost action, leaving once the vehicle is on the ground."""

from __future__ import annotations

import faulthandler
import gc
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING

from groundstation.core.config import SessionConfig
from groundstation.core.state_table import ON_THE_GROUND, CommandRefused
from groundstation.service.session.boundary import served
from groundstation.service.session.orphans import note_flight_process
from protocols.messages import Message
from protocols.scheduling import FLIGHT_PRIORITY, real_time
from protocols.status import LoopStats

BATCH_S = 0.02
BRIDGE_DEPTH = 20_000  # bus messages held for the API process (about 40 s of traffic) before the oldest go
RETRY_S = 2.0  # a vehicle that is not there yet: try again this often (the server keeps serving)
STATION_LOST_S = 10.0  # the API process gone this long: the flight process does the pilot-lost action

if TYPE_CHECKING:  # (imported when the process runs: the API process never needs the session's code)
    from groundstation.service.session.session import Session


class _Bridge:
    """Every bus message, collected in the publishers' threads and sent on in batches; if the API
    process stops reading, the oldest give way and are counted."""

    def __init__(self, out: Connection) -> None:
        self.out = out
        self.pending: deque[tuple[str, Message]] = deque(maxlen=BRIDGE_DEPTH)
        self.dropped = 0
        self.stop = threading.Event()
        self._lock = threading.Lock()

    def collect(self, topic: str, msg: Message) -> None:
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


def main(cfg: SessionConfig, cmd: Connection, topics: Connection) -> None:
    """The flight process: `cmd` carries the API process's calls, `topics` the bus's batches back."""
    priority = real_time(FLIGHT_PRIORITY)  # first, so that cflib's threads inherit it
    from groundstation.core import log_lines
    from groundstation.core.bus import Bus
    from groundstation.service.session.session import Session  # noqa: F811 - (the runtime import of the name typed above)

    faulthandler.register(signal.SIGUSR1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal's Ctrl-C reaches the whole group; the server stops us
    sys.setswitchinterval(0.001)  # a thread holding the GIL hands it to a waiting tick within 1 ms
    bus = Bus()
    session = Session(bus, cfg)
    note_flight_process(cfg.run_dir)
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


