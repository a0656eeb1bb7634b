"""A flight's log as the flight report reads it: its messages from our own JSON topics and the
file's metadata (the mission a flight flew), the flight's phases from the session's states and the
mission's progress (take-off, each leg, holds, fault recovery, return, landing), each with its
duration, distance, energy and altitude range, and its summary: waypoints reached and their
errors, flight time, energy against the pre-flight prediction, faults.

Apart from the drawing (groundstation/adapters/recorder/flight_report.py), so that what a flight did can be
read without matplotlib; the Foxglove channels are not read."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import numpy as np
from mcap.reader import make_reader

from groundstation.adapters.recorder.check import DAMAGE, LogError, verify
from groundstation.adapters.recorder.progress import open_log
from groundstation.core.mission.model import Mission, MissionError, parse_mission
from groundstation.core.state_table import AIRBORNE
from protocols.errors import ProtocolError
from protocols.json_types import JsonObject
from protocols.messages import (
    TOPICS,
    Battery,
    Detections,
    DutyCycle,
    FaultStatus,
    FlightState,
    LinkHealth,
    Message,
    MissionStatus,
    SessionEvent,
    Setpoint,
    from_jsonable,
)
from protocols.states import EventKind, MissionState, SessionState

READ = (FlightState, Setpoint, Battery, DutyCycle, FaultStatus, LinkHealth, SessionEvent, MissionStatus, Detections)
TOUCHDOWN_STATES = frozenset({SessionState.LANDED, SessionState.EMERGENCY_STOPPED, SessionState.DISARMED})
MIN_PHASE_S = 0.05  # shorter is the mission's first status catching up with the session's transition
UNREADABLE = (*DAMAGE, msgspec.DecodeError, KeyError)


# --- reading the log ----------------------------------------------------------------------------
M = TypeVar("M", bound=Message)


@dataclass
class FlightLog:
    """One flight's messages (typed, as the bus carried them, in time order, per class) and metadata."""

    path: Path
    messages: dict[type, list[Any]]  # (Any: each list holds its key's messages; `of` gives them typed)
    metadata: dict[str, dict[str, str]]
    t0_ns: int = 0  # arming (or the first message): the report's time zero
    mission: Mission | None = None
    mission_id: str | None = None

    def of(self, cls: type[M]) -> list[M]:
        """Every message of class `cls`, in time order."""
        return self.messages.get(cls, [])

    def t(self, cls: type[Message]) -> np.ndarray:
        """Seconds since arming of each message of `cls`."""
        return np.array([(m.t_ns - self.t0_ns) / 1e9 for m in self.of(cls)], dtype=float)

    def values(self, cls: type[M], field_of: Callable[[M], float | None]) -> np.ndarray:
        """One number of every message of `cls` (`field_of` picks it: typed, not named), None as NaN."""
        vals = (field_of(m) for m in self.of(cls))
        return np.array([math.nan if v is None else float(v) for v in vals], dtype=float)


def _decode(path: Path) -> tuple[dict[type, list[Any]], dict[str, dict[str, str]]]:
    messages: dict[type, list[Any]] = {cls: [] for cls in READ}
    try:
        with open_log(path) as f:
            reader = make_reader(f)
            for _schema, channel, message in reader.iter_messages(topics=[c.TOPIC for c in READ],
                                                                  log_time_order=True):
                if channel.message_encoding == "json":
                    cls = TOPICS[channel.topic]
                    try:
                        messages[cls].append(from_jsonable(cls, msgspec.json.decode(message.data)))
                    except (ProtocolError, TypeError) as exc:
                        raise LogError(f"{path}: {channel.topic}: {exc} (written by another version of "
                                       "beavis-gs?)") from None
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except UNREADABLE as exc:
        raise LogError(f"{path}: cannot read it: {type(exc).__name__}: {exc} (`beavis-gs logs check` says more; an "
                       "unfinished file needs `beavis-gs logs recover` first)") from None
    return messages, metadata


def read_flight(path: Path) -> FlightLog:
    """The flight in an MCAP log (read whole with its CRCs first); LogError if it is not one, or
    holds no flight."""
    verify(path)
    messages, metadata = _decode(path)
    log = FlightLog(path, messages, metadata)
    if not log.of(FlightState):
        raise LogError(f"{path}: no flight data (no {FlightState.TOPIC} message): the flights are the "
                       "*-flight.mcap files")
    events = log.of(SessionEvent)
    if not any(e.to_state in AIRBORNE for e in events):
        raise LogError(f"{path}: no flight data: the session never left the ground in this file")
    armed = [e.t_ns for e in events if e.to_state == SessionState.ARMED]
    log.t0_ns = armed[0] if armed else min(msgs[0].t_ns for msgs in messages.values() if msgs)
    _attach_mission(log)
    return log


def _attach_mission(log: FlightLog) -> None:
    """The mission the flight flew, from the file's metadata (None if it flew none, or it is unreadable)."""
    ids = [m.mission_id for m in log.of(MissionStatus) if m.mission_id]
    for name, data in log.metadata.items():
        if name.startswith("mission ") and "mission" in data and (not ids or data.get("id") == ids[-1]):
            try:
                log.mission, log.mission_id = parse_mission(data["mission"]), data.get("id")
            except MissionError:
                continue


# --- what the flight did ------------------------------------------------------------------------
@dataclass
class Phase:
    label: str
    kind: str  # take-off, leg, hold, fault recovery, return, landing, link lost or other
    start_s: float
    end_s: float
    distance_m: float = 0.0
    energy_mAh: float = 0.0
    z_min_m: float = math.nan
    z_max_m: float = math.nan

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


def _label(state: SessionState | None, mission_state: MissionState, leg: int,
           before: str | None) -> tuple[str, str] | None:
    """The phase (label, kind) of the session in `state` with the mission in `mission_state` on
    `leg`; None on the ground."""
    S, M = SessionState, MissionState
    if state == S.MISSION:
        named = {M.IDLE: ("take-off", "take-off") if before is None else ("mission", "other"),
                 M.CLIMBING: ("take-off", "take-off"), M.FLYING: (f"leg {leg + 1}: to waypoint {leg + 1}", "leg"),
                 M.HOLDING: (f"hold at waypoint {leg + 1}", "hold"), M.PAUSED: ("mission paused", "hold")}
        return named.get(mission_state, ("mission", "other"))
    if state == S.HOLDING:
        return ("take-off and hold", "take-off") if before is None else ("hold", "hold")
    return {S.FAULT_RECOVERY: ("fault recovery", "fault recovery"), S.RETURNING: ("return", "return"),
            S.LANDING: ("landing", "landing"), S.DISCONNECTED: ("link lost", "link lost")}.get(state) if state else None


def _marks(log: FlightLog) -> list[tuple[int, str, Any]]:
    """The session's transitions and the mission's progress, in time order."""
    marks: list[tuple[int, str, Any]] = [(e.t_ns, "state", e.to_state) for e in log.of(SessionEvent)
                                         if e.from_state != e.to_state]
    marks += [(m.t_ns, "mission", (m.state, m.leg)) for m in log.of(MissionStatus)]
    return sorted(marks, key=lambda m: m[0])


def phases(log: FlightLog) -> list[Phase]:
    """The flight cut where the session's state or the mission's leg and phase change."""
    out: list[Phase] = []
    state, mission, current = None, (MissionState.IDLE, 0), None
    last_s = float(log.t(FlightState)[-1])
    for t_ns, what, value in _marks(log):
        state, mission = (value, mission) if what == "state" else (state, value)
        label = _label(state, mission[0], mission[1], out[-1].label if out else None)
        t_s = (t_ns - log.t0_ns) / 1e9
        if label == current:
            continue
        if out and math.isnan(out[-1].end_s):
            out[-1].end_s = t_s
        if label is not None:
            out.append(Phase(label[0], label[1], t_s, math.nan))
        current = label
    if out and math.isnan(out[-1].end_s):
        out[-1].end_s = max(last_s, out[-1].start_s)
    out = [p for p in out if p.duration_s >= MIN_PHASE_S]
    for p in out:
        _measure(log, p)
    return out


def _measure(log: FlightLog, p: Phase) -> None:
    t = log.t(FlightState)
    inside = np.flatnonzero((t >= p.start_s) & (t <= p.end_s))
    if inside.size:
        lo, hi = max(int(inside[0]) - 1, 0), int(inside[-1]) + 1
        xyz = np.array([(m.x, m.y, m.z) for m in log.of(FlightState)[lo:hi]], dtype=float)
        p.distance_m = float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())
        z = xyz[1:, 2] if hi - lo > 1 else xyz[:, 2]
        p.z_min_m, p.z_max_m = float(z.min()), float(z.max())
    p.energy_mAh = used_mAh(log, p.end_s) - used_mAh(log, p.start_s)


def used_mAh(log: FlightLog, t_s: float) -> float:
    """Charge used since power-on at `t_s`, as the station counts it (0 without battery messages)."""
    if not log.of(Battery):
        return 0.0
    return float(np.interp(t_s, log.t(Battery), log.values(Battery, lambda b: b.used_mAh)))


@dataclass
class Summary:
    takeoff_s: float
    touchdown_s: float
    final_state: str
    reached: list[tuple[int, float, float]] = field(default_factory=list)  # waypoint (1-based), error m, at s
    faults: list[JsonObject] = field(default_factory=list)
    energy_mAh: float = 0.0
    predicted_energy_mAh: float | None = None
    predicted_time_s: float | None = None

    @property
    def flight_time_s(self) -> float:
        return self.touchdown_s - self.takeoff_s


def summarise(log: FlightLog) -> Summary:
    """Take-off to touchdown, waypoints reached, faults, energy against the prediction."""
    rel = [((e.t_ns - log.t0_ns) / 1e9, e) for e in log.of(SessionEvent) if e.from_state != e.to_state]
    takeoff = next(t for t, e in rel if e.to_state in AIRBORNE)
    down = next(((t, str(e.to_state)) for t, e in rel if t > takeoff and e.to_state in TOUCHDOWN_STATES), None)
    last_state = rel[-1][1].to_state if rel else "unknown"
    end_s, final = down if down else (float(log.t(FlightState)[-1]), f"{last_state} (the log ends in flight)")
    s = Summary(takeoff, end_s, final)
    s.energy_mAh = used_mAh(log, end_s) - used_mAh(log, takeoff)
    s.reached = _reached(log)
    s.faults = _faults(log)
    _predict(log, s)
    return s


def _reached(log: FlightLog) -> list[tuple[int, float, float]]:
    """Each waypoint as it was reached: the status's `reached` grows by one while `leg` still names it."""
    out: list[tuple[int, float, float]] = []
    seen = 0
    for m in log.of(MissionStatus):
        if len(m.reached) > seen:
            out.append((m.leg + 1, float(m.reached[-1]), (m.t_ns - log.t0_ns) / 1e9))
        seen = max(seen, len(m.reached))
    return out


def _faults(log: FlightLog) -> list[JsonObject]:
    """Each detected rotor fault once, with how long after an injection (emulated vehicle) it came."""
    injected = [(e.t_ns - log.t0_ns) / 1e9 for e in log.of(SessionEvent)
                if e.kind == EventKind.FAULT and e.reason.startswith("injected motor")]
    out: list[JsonObject] = []
    for f in log.of(FaultStatus):
        key = (f.motor, f.t_detect_s)
        if f.detected and (not out or out[-1]["key"] != key):
            t_s = (f.t_ns - log.t0_ns) / 1e9
            before = [i for i in injected if i <= t_s]
            out.append({"key": key, "motor": f.motor, "t_s": t_s, "confidence": f.confidence,
                        "detector": f.detector, "after_injection_s": t_s - before[-1] if before else None})
    return out


def _predict(log: FlightLog, s: Summary) -> None:
    """The pre-flight estimate the session made when the mission started (its energy profile, the
    charge then, from where the vehicle was), as /mission/status carried it."""
    made = next((m for m in log.of(MissionStatus) if m.predicted_energy_mAh is not None), None)
    if made is not None:
        s.predicted_energy_mAh, s.predicted_time_s = made.predicted_energy_mAh, made.predicted_flight_time_s
