"""A recorded flight played back onto the station's bus, so that the same UI and API show a past
flight as they showed it live: every topic at its recorded pace (times `speed`), with play,
pause, a jump to any moment, and the speed changed on the way.

`Replay` stands where the flight process stands (it is a `FlightApi`), and it refuses every
command: a replay has no vehicle, and nothing in it can reach one. Each message is published
with the monotonic time of its playing as its `t_ns`, as a live message would be (the panes'
clocks and rates are the monotonic clock's); the recorded time is the replay's position."""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from bisect import bisect_right
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from mcap.reader import make_reader

from groundstation.adapters.recorder.check import LogError, verify
from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.mission.model import Mission
from groundstation.core.state_table import CommandRefused
from protocols.commands import COMMANDS
from protocols.control_lines import Injection, SimTruth
from protocols.errors import ProtocolError
from protocols.json_types import JsonObject
from protocols.messages import (
    TOPICS,
    Battery,
    FaultStatus,
    FlightState,
    LinkHealth,
    Message,
    MissionStatus,
    RecorderStatus,
    SessionEvent,
    from_jsonable,
)
from protocols.states import BatteryState, SessionState
from protocols.status import (
    Box,
    FaultRecord,
    FlightSummary,
    LinkState,
    LoopStats,
    MissionProgress,
    ParamInfo,
    Reached,
    ReplayState,
    VehicleSnapshot,
)

SPEEDS = (0.1, 10.0)
BATCH_S = 0.02  # published in batches, as the flight process's bridge does
FENCE = Box((-5.0, -5.0, 0.0), (5.0, 5.0, 4.0))  # (the session's default, for a flight without a mission)
NO_BATTERY = Battery(t_ns=0, vbat_v=math.nan, charge_pct=math.nan, current_a=0.0, used_mAh=0.0, remaining_s=None,
                     state=BatteryState.OK)


class Replay:
    """A flight log (finished, CRC-checked) played onto `receive`, in the flight process's place."""

    emulated = False

    def __init__(self, path: Path, receive: Callable[[list[tuple[str, Message]]], None], speed: float = 1.0) -> None:
        check = verify(path)
        self.path, self._receive = path, receive
        self._times: list[int] = []  # log time, ns, of each message below
        self._messages: list[tuple[str, Message]] = []
        self._mission: JsonObject | None = None
        self._mission_json = ""
        self._params: dict[str, ParamInfo] = {}
        self._load(path, check.metadata)
        if not self._messages:
            raise LogError(f"{path}: it holds none of the station's topics: nothing to replay")
        self._t0 = self._times[0]
        self.duration_s = (self._times[-1] - self._t0) / 1e9
        self._lock = threading.Condition()
        self._index = 0  # the next message to play
        self._position_ns = 0  # log time since the start, at `_anchor` (monotonic ns) while playing
        self._anchor = time.monotonic_ns()
        self._speed = check_speed(speed)
        self._playing = True
        self._latest: JsonObject = {}
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="replay", daemon=True)
        self._thread.start()

    def _load(self, path: Path, metadata: dict[str, dict[str, str]]) -> None:
        try:
            with open(path, "rb") as f:
                for _s, channel, message in make_reader(f, validate_crcs=True).iter_messages():
                    cls = TOPICS.get(channel.topic)
                    if cls is None or cls is RecorderStatus or channel.message_encoding != "json":
                        continue  # (Foxglove views derive from these; the recorder status is not the flight)
                    self._times.append(message.log_time)
                    self._messages.append((channel.topic, from_jsonable(cls, json.loads(message.data))))
        except (ProtocolError, ValueError, TypeError) as exc:
            raise LogError(f"{path}: a message does not decode: {exc}") from None
        for name, data in metadata.items():
            if name.startswith("mission ") and "mission" in data:
                self._mission_json = data["mission"]
                self._mission = json.loads(data["mission"])
        self._params = {name: ParamInfo(name, float(v) if v else None, "", False)
                        for name, v in metadata.get("parameters", {}).items()}

    # --- playing ---------------------------------------------------------------------------
    def _position(self) -> int:
        """Log time since the start, ns (under the lock)."""
        if not self._playing:
            return self._position_ns
        return min(self._position_ns + round((time.monotonic_ns() - self._anchor) * self._speed),
                   self._times[-1] - self._t0)

    def _run(self) -> None:
        while True:
            with self._lock:
                if self._closed:
                    return
                due = bisect_right(self._times, self._t0 + self._position()) if self._playing else self._index
                batch = self._messages[self._index:due]
                self._index = due
                if self._playing and due >= len(self._messages):
                    self._position_ns, self._playing = self._times[-1] - self._t0, False  # the end: stop there
            if batch:
                self._publish(batch)
            with self._lock:
                if not self._closed:
                    self._lock.wait(BATCH_S)

    def _publish(self, batch: list[tuple[str, Message]]) -> None:
        now = time.monotonic_ns()
        out = [(topic, dataclasses.replace(msg, t_ns=now)) for topic, msg in batch]
        for topic, msg in out:
            self._latest[topic] = msg
        self._receive(out)

    def control(self, playing: bool | None = None, position_s: float | None = None,
                speed: float | None = None) -> ReplayState:
        """Play or pause, jump to a moment (the latest of every topic up to it is shown at once),
        change the speed; ValueError names a position or a speed out of range."""
        if position_s is not None and not 0.0 <= position_s <= self.duration_s:
            raise ValueError(f"position {position_s:g} s is outside the flight (0 to {self.duration_s:.1f} s)")
        with self._lock:
            self._position_ns, self._anchor = self._position(), time.monotonic_ns()
            if speed is not None:
                self._speed = check_speed(speed)
            if playing is not None:
                self._playing = playing
            jump = None
            if position_s is not None:
                self._position_ns = round(position_s * 1e9)
                self._index = bisect_right(self._times, self._t0 + self._position_ns)
                jump = {topic: msg for topic, msg in self._messages[:self._index]}  # each topic's latest
            self._lock.notify_all()
        if jump:
            self._publish(list(jump.items()))
        return self.state()

    def state(self) -> ReplayState:
        with self._lock:
            position = self._position()
            return ReplayState(self.path.name, round(self.duration_s, 3), round(position / 1e9, 3), self._speed,
                               self._playing, self._t0 / 1e9, self._mission_json)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._lock.notify_all()
        self._thread.join(timeout=5.0)

    # --- FlightApi: what the replay shows ----------------------------------------------------
    def status(self) -> VehicleSnapshot:
        latest = dict(self._latest)
        fs: FlightState | None = latest.get(FlightState.TOPIC)
        event: SessionEvent | None = latest.get(SessionEvent.TOPIC)
        health: LinkHealth | None = latest.get(LinkHealth.TOPIC)
        ms: MissionStatus | None = latest.get(MissionStatus.TOPIC)
        fault: FaultStatus | None = latest.get(FaultStatus.TOPIC)
        mission = self._mission or {}
        fence = mission.get("geofence")
        return VehicleSnapshot(
            state=event.to_state if event else SessionState.DISARMED,
            link=LinkState(bool(health.connected) if health else False, f"replay of {self.path.name}"),
            emulated=False,
            position_m=(fs.x, fs.y, fs.z) if fs else (0.0, 0.0, 0.0),
            yaw_deg=round(math.degrees(fs.yaw), 1) if fs else 0.0,
            separation_m=fs.sep if fs else 0.0,
            battery=latest.get(Battery.TOPIC, NO_BATTERY),
            mission=None if ms is None else MissionProgress(
                ms.mission_id, ms.leg, ms.of_legs, ms.state,
                tuple(Reached(i + 1, e) for i, e in enumerate(ms.reached)), ()),
            faults=(FaultRecord(fault.motor, fault.t_detect_s, fault.confidence, fault.detector),)
            if fault is not None and fault.detected and fault.motor else (),
            geofence=Box(tuple(fence["min"]), tuple(fence["max"])) if fence else FENCE,
            recovery=tuple(mission.get("recovery", (0.0, 0.0, 1.0))),
            calibrated=True,
            flight=self.flight_summary(),
            replay=True,
        )

    def flight_summary(self) -> FlightSummary:
        b = self._latest.get(Battery.TOPIC)
        return FlightSummary(None, b.used_mAh if b else 0.0, None, None)

    def loop_stats(self, window_s: float = 60.0) -> LoopStats:
        return LoopStats(window_s=window_s, priority="replay")

    def params(self) -> dict[str, ParamInfo]:
        return dict(self._params)

    def truth(self) -> SimTruth:
        raise CommandRefused("a replay has no simulator truth", 404)

    def _refuse(self, what: str) -> NoReturn:
        raise CommandRefused(f"this is a replay of {self.path.name}: it commands no vehicle ({what} refused)")

    # Every command: refused, whoever asks, named as the table names it.
    def command(self, /, name: str, by: str = "pilot", **args: object) -> object:
        spec = COMMANDS.get(name)
        return self._refuse(spec.noun if spec else name)

    def check_mission(self, mission: Mission) -> EnergyEstimate: return self._refuse("mission check")
    def set_param(self, name: str, value: float) -> float: return self._refuse(f"writing {name}")
    def inject(self, what: Injection) -> None: self._refuse("injection")

    def pilot_lost(self, pilot: str, why: str) -> None:
        """A replay flies nothing: a page closing changes nothing."""


def check_speed(speed: float) -> float:
    if not SPEEDS[0] <= speed <= SPEEDS[1]:
        raise ValueError(f"speed {speed:g} is outside {SPEEDS[0]:g} to {SPEEDS[1]:g}")
    return float(speed)
