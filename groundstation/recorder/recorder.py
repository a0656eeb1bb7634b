"""The flight recorder: every bus topic into MCAP, written by its own thread from a bounded queue,
so that a slow or full disk never reaches the flight (a full queue drops, and counts the drop).

One file per flight, from arming to disarming (touchdown, disarm, emergency stop), and one per
run of the station for everything on the ground between flights: a flight is what a user takes
home and sends on, and the ground file keeps the connection, calibration and planning without
padding every flight with them. Each file carries the station's version and, from the flight
process, the link and the vehicle's parameters as metadata; a flight's file also the mission.

If writing fails (a full disk, a directory gone or unwritable), recording stops with the reason
on `/recorder/status` and a session event; the flight goes on."""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from groundstation.bus import Bus
from groundstation.recorder.foxglove import FoxgloveView
from groundstation.recorder.logfile import LogClock, LogFile, unused_path
from groundstation.recorder.metadata import Metadata
from groundstation.session.states import SessionState as S
from protocols.messages import MissionStatus, RecorderStatus, SessionEvent

FLIGHT_ENDS = frozenset({S.DISARMED.value, S.LANDED.value, S.EMERGENCY_STOPPED.value})
STATUS_S = 1.0
BATCH = 256  # messages the writer takes from the queue at once


class Recorder:
    def __init__(self, bus: Bus, log_dir: str | Path, depth: int = 100_000,
                 metadata: Callable[[], Metadata] | None = None,
                 mission: Callable[[str], dict[str, str]] | None = None, balloon_diameter_m: float = 0.61) -> None:
        """`metadata()`: what each new file records about the station and the vehicle;
        `mission(id)`: the mission a flight starts, recorded in its file. Both are called on the
        writer thread; a failure leaves them out, never the file."""
        self.bus = bus
        self.dir = Path(log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.clock = LogClock()
        self._metadata = metadata
        self._mission = mission
        self._missions_noted: set[str] = set()
        self.view = FoxgloveView(balloon_diameter_m)
        self.ground = self._open("ground")
        self.flight: LogFile | None = None
        self.files: list[Path] = [self.ground.path]
        self.flights: list[Path] = []
        self._queue: queue.Queue[tuple[str, Any] | None] = queue.Queue(maxsize=depth)
        self.dropped = 0
        self.written = 0
        self.error: str | None = None
        self._state = ""  # the session's, as its events tell it
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()
        bus.on_every(self._offer)

    @property
    def path(self) -> Path:
        """The file written now (the flight's while there is one)."""
        return (self.flight or self.ground).path

    def _open(self, kind: str) -> LogFile:
        meta: Metadata = {}
        if self._metadata is not None:
            try:
                meta = self._metadata()
            except Exception:  # noqa: BLE001 - metadata is a courtesy; the log itself must start
                meta = {}
        return LogFile(unused_path(self.dir, f"beavis-{time.strftime('%Y%m%d-%H%M%S')}-{kind}"), self.clock, meta)

    def _offer(self, topic: str, msg: Any) -> None:
        try:
            self._queue.put_nowait((topic, msg))
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        next_status = time.monotonic()
        while True:
            got = self._take()
            closing = None in got
            if self.error is None:
                try:
                    for item in got:
                        if item is not None:
                            self._write(*item)
                    (self.flight or self.ground).tick()
                except OSError as exc:
                    self._stop_recording(exc)
            if closing:
                return
            if time.monotonic() >= next_status:
                next_status += STATUS_S
                self._publish_status()

    def _take(self) -> list[tuple[str, Any] | None]:
        """What the queue holds, up to BATCH, waiting up to 0.2 s for the first (when nothing
        comes, the chunk still closes on time and the status still goes out)."""
        try:
            got = [self._queue.get(timeout=0.2)]
        except queue.Empty:
            return []
        try:
            while len(got) < BATCH:
                got.append(self._queue.get_nowait())
        except queue.Empty:
            pass
        return got

    def _write(self, topic: str, msg: Any) -> None:
        event = msg if isinstance(msg, SessionEvent) else None
        if event is not None:
            self._state = event.to_state
        if event is not None and event.to_state == S.ARMED.value and self.flight is None:
            self.ground.flush()
            self.flight = self._open("flight")
            self.files.append(self.flight.path)
            self.flights.append(self.flight.path)
            self._missions_noted = set()
        log = self.flight or self.ground
        log_time = log.add(topic, msg)
        for ftopic, fmsg in self.view.convert(msg, log_time):
            log.add_foxglove(ftopic, fmsg, log_time)
        self.written += 1
        mission_id = msg.mission_id if isinstance(msg, MissionStatus) else None
        if self.flight is not None and mission_id and mission_id not in self._missions_noted:
            self._missions_noted.add(mission_id)
            self._note_mission(self.flight, mission_id)
        if self.flight is not None and event is not None and event.to_state in FLIGHT_ENDS:
            self.flight.close()
            self.flight = None

    def _note_mission(self, log: LogFile, mission_id: str) -> None:
        if self._mission is None:
            return
        try:
            data = self._mission(mission_id)
        except Exception:  # noqa: BLE001 - as for the metadata
            return
        log.add_metadata(f"mission {mission_id}", data)
        if "mission" in data:
            self.view.set_mission(data["mission"])

    def _stop_recording(self, exc: OSError) -> None:
        self.error = f"recording stopped: cannot write {self.path.name}: {exc.strerror or exc}"
        for f in (self.flight, self.ground):
            if f is not None:
                try:
                    f.close()
                except OSError:
                    pass  # (what reached the disk stays recoverable)
        self._publish_status()
        self.bus.publish(SessionEvent(time.monotonic_ns(), self._state, self._state, self.error, "auto", "recorder"))

    def _publish_status(self) -> None:
        self.bus.publish(RecorderStatus(time.monotonic_ns(), "" if self.error else str(self.path),
                                        tuple(str(p) for p in self.files), self.written, self.dropped, self.error))

    def close(self) -> None:
        """Drain the queue and finish the files (summary, index and footer)."""
        self.bus.off_every(self._offer)
        self._queue.put(None)
        self._thread.join(timeout=10.0)
        if self.error is None:
            for f in (self.flight, self.ground):
                if f is not None:
                    f.close()
