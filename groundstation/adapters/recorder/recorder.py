"""The flight recorder: every bus topic into MCAP, written by its own thread from a bounded queue,
so that a slow or full disk never reaches the flight (a full queue drops, and counts the drop).

One file per flight, from arming to disarming (touchdown, disarm, emergency stop), and one per
run of the station for everything on the ground between flights: a flight is what a user takes
home and sends on, and the ground file keeps the connection, calibration and planning without
padding every flight with them. Each file carries the station's version and, from the flight
process, the link and the vehicle's parameters as metadata; a flight's file also the mission.

If writing fails (a full disk, a directory gone or unwritable, or any error of ours or of the
libraries'), recording stops with the reason on `/recorder/status` and a session event, and the
status goes on being published every second; the flight goes on."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

from groundstation.adapters.recorder.foxglove import CAMERA_FPS, FoxgloveView
from groundstation.adapters.recorder.logfile import LogClock, LogFile, unused_path
from groundstation.adapters.recorder.metadata import Metadata
from groundstation.core.bus import Bus, Inbox
from groundstation.core.config import BALLOON_DIAMETER_M
from protocols.messages import Message, MissionStatus, RecorderStatus, SessionEvent, as_json, severity_of
from protocols.states import EventKind
from protocols.states import SessionState as S

FLIGHT_ENDS = frozenset({S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED})
STATUS_S = 1.0


class Recorder:
    def __init__(self, bus: Bus, log_dir: str | Path, depth: int = 100_000,
                 metadata: Callable[[], Metadata] | None = None,
                 mission: Callable[[str], dict[str, str]] | None = None,
                 balloon_diameter_m: float = BALLOON_DIAMETER_M, camera_fps: float | None = CAMERA_FPS) -> None:
        """`metadata()`: what each new file records about the station and the vehicle;
        `mission(id)`: the mission a flight starts, recorded in its file. Both are called on the
        writer thread; a failure leaves them out, never the file. `camera_fps`: the front
        camera's frames kept per second (None: every one)."""
        self.bus = bus
        self.dir = Path(log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.clock = LogClock()
        self._metadata = metadata
        self._mission = mission
        self._missions_noted: set[str] = set()
        self.view = FoxgloveView(balloon_diameter_m, camera_fps)
        self.ground = self._open("ground")
        self.flight: LogFile | None = None
        self.files: list[Path] = [self.ground.path]
        self.flights: list[Path] = []
        self.written = 0
        self.error: str | None = None
        self._state = S.DISCONNECTED  # the session's, as its events tell it
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._inbox = Inbox(bus, depth)
        self._thread.start()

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

    @property
    def dropped(self) -> int:
        """Messages the full queue refused."""
        return self._inbox.dropped

    def _run(self) -> None:
        next_status = time.monotonic()
        while True:
            got = self._inbox.take(timeout=0.2)  # (nothing in 0.2 s: the chunk still closes, the status goes out)
            if got is None:
                return
            if self.error is None:
                try:
                    for topic, msg in got:
                        self._write(topic, msg)
                    (self.flight or self.ground).tick()
                except Exception as exc:  # noqa: BLE001 - any failure stops recording out loud, never the thread
                    self._stop_recording(exc)
            if time.monotonic() >= next_status:
                next_status += STATUS_S
                self._publish_status()

    def _write(self, topic: str, msg: Message) -> None:
        event = msg if isinstance(msg, SessionEvent) else None
        if event is not None:
            self._state = event.to_state
        if event is not None and event.to_state == S.ARMED and self.flight is None:
            self.ground.flush()
            self.flight = self._open("flight")
            self.files.append(self.flight.path)
            self.flights.append(self.flight.path)
            self._missions_noted = set()
        log = self.flight or self.ground
        # (a front frame goes as Foxglove's image only, at the recorded rate: FrontFrame.AS_JSON)
        log_time = log.add(topic, msg) if as_json(type(msg)) else log.clock.wall_ns(msg.t_ns)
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

    def _stop_recording(self, exc: Exception) -> None:
        if isinstance(exc, OSError):
            self.error = f"recording stopped: cannot write {self.path.name}: {exc.strerror or exc}"
        else:
            self.error = f"recording stopped: {type(exc).__name__} while writing {self.path.name}: {exc}"
        for f in (self.flight, self.ground):
            if f is not None:
                try:
                    f.close()
                except Exception:  # noqa: BLE001 - (what reached the disk stays recoverable)
                    pass
        self._publish_status()
        self.bus.publish(SessionEvent(t_ns=time.monotonic_ns(), from_state=self._state, to_state=self._state,
                                      reason=self.error, by="auto", kind=EventKind.RECORDER,
                                      severity=severity_of(EventKind.RECORDER, self._state, self.error)))

    def _publish_status(self) -> None:
        self.bus.publish(RecorderStatus(t_ns=time.monotonic_ns(), file="" if self.error else str(self.path),
                                        files=tuple(str(p) for p in self.files), written=self.written,
                                        dropped=self.dropped, error=self.error))

    def close(self) -> None:
        """Drain the queue and finish the files (summary, index and footer)."""
        self._inbox.close()
        self._thread.join(timeout=10.0)
        if self.error is None:
            for f in (self.flight, self.ground):
                if f is not None:
                    f.close()
