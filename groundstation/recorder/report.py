"""The flight report: one flight's log as a single self-contained HTML page (plots inline as SVG,
no script, nothing fetched), for the person who flew it and whoever they send it to.

It shows the trajectory from above and in 3D with the waypoints and the geofence; altitude and
separation against the setpoint; battery voltage and the predicted remaining time; each motor's
duty cycle; the faults on a timeline; the link's quality; the flight's phases from the session's
states and the mission's progress (take-off, each leg, holds, fault recovery, return, landing),
each with its duration, distance, energy and altitude range; and a summary: waypoints reached
and their errors, flight time, energy against the pre-flight prediction, faults.

Everything comes from our own JSON topics and the file's metadata (the mission a flight flew);
the Foxglove channels are not read."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
from mcap.reader import make_reader

from groundstation import report_page as doc
from groundstation.mission.model import Mission, MissionError, parse_mission
from groundstation.recorder.check import DAMAGE, LogError, verify
from groundstation.recorder.progress import open_log
from groundstation.session.states import AIRBORNE
from protocols.errors import ProtocolError
from protocols.messages import (
    TOPICS,
    Battery,
    DutyCycle,
    FaultStatus,
    FlightState,
    LinkHealth,
    MissionStatus,
    SessionEvent,
    Setpoint,
    from_jsonable,
)
from protocols.telemetry import PWM_MAX

READ = (FlightState.TOPIC, Setpoint.TOPIC, Battery.TOPIC, DutyCycle.TOPIC, FaultStatus.TOPIC, LinkHealth.TOPIC,
        SessionEvent.TOPIC, MissionStatus.TOPIC)
AIRBORNE_STATES = frozenset(s.value for s in AIRBORNE)
TOUCHDOWN_STATES = frozenset({"landed", "emergency_stopped", "disarmed"})
MIN_PHASE_S = 0.05  # shorter is the mission's first status catching up with the session's transition
MAX_POINTS = 3000  # per line drawn: a long flight is thinned, never its phases' figures
PHASE_COLOURS = {"take-off": "#f5cba7", "leg": "#aed6f1", "hold": "#d5f5e3", "fault recovery": "#f5b7b1",
                 "return": "#d7bde2", "landing": "#fad7a0", "link lost": "#d5d8dc", "other": "#eaeded"}
STATE_COLOURS = {"armed": "#d5d8dc", "holding": "#82e0aa", "mission": "#5dade2", "returning": "#af7ac5",
                 "fault_recovery": "#ec7063", "landing": "#f5b041", "landed": "#abb2b9", "disconnected": "#566573",
                 "emergency_stopped": "#922b21", "disarmed": "#abb2b9"}
UNREADABLE = (*DAMAGE, msgspec.DecodeError, KeyError)
NOTABLE_KINDS = frozenset({"fault", "battery", "geofence", "link", "recorder"})


# --- reading the log ----------------------------------------------------------------------------
@dataclass
class FlightLog:
    """One flight's messages (as their JSON fields, in time order, per topic) and metadata."""

    path: Path
    rows: dict[str, list[dict[str, Any]]]
    metadata: dict[str, dict[str, str]]
    t0_ns: int = 0  # arming (or the first message): the report's time zero
    mission: Mission | None = None
    mission_id: str | None = None

    def t(self, topic: str) -> np.ndarray:
        """Seconds since arming of each message of `topic`."""
        return np.array([(r["t_ns"] - self.t0_ns) / 1e9 for r in self.rows[topic]], dtype=float)

    def col(self, topic: str, name: str, index: int | None = None) -> np.ndarray:
        """One field of every message of `topic` (an element of it for a tuple), null as NaN."""
        vals = (r[name] if index is None else r[name][index] for r in self.rows[topic])
        return np.array([math.nan if v is None else float(v) for v in vals], dtype=float)


def _decode(path: Path) -> tuple[dict[str, list[dict[str, Any]]], dict[str, dict[str, str]]]:
    rows: dict[str, list[dict[str, Any]]] = {t: [] for t in READ}
    try:
        with open_log(path) as f:
            reader = make_reader(f)
            for _schema, channel, message in reader.iter_messages(topics=list(READ), log_time_order=True):
                if channel.message_encoding == "json":
                    rows[channel.topic].append(msgspec.json.decode(message.data))
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except UNREADABLE as exc:
        raise LogError(f"{path}: cannot read it: {type(exc).__name__}: {exc} (`beavis-gs logs check` says more; an "
                       "unfinished file needs `beavis-gs logs recover` first)") from None
    for topic, msgs in rows.items():
        if msgs:
            try:
                from_jsonable(TOPICS[topic], msgs[0])  # the fields are the ones this version reads
            except (ProtocolError, TypeError) as exc:
                raise LogError(f"{path}: {topic}: {exc} (written by another version of beavis-gs?)") from None
    return rows, metadata


def read_flight(path: Path) -> FlightLog:
    """The flight in an MCAP log (read whole with its CRCs first); LogError if it is not one, or
    holds no flight."""
    verify(path)
    rows, metadata = _decode(path)
    if not rows[FlightState.TOPIC]:
        raise LogError(f"{path}: no flight data (no {FlightState.TOPIC} message): the flights are the "
                       "*-flight.mcap files")
    events = rows[SessionEvent.TOPIC]
    if not any(e["to_state"] in AIRBORNE_STATES for e in events):
        raise LogError(f"{path}: no flight data: the session never left the ground in this file")
    log = FlightLog(path, rows, metadata)
    armed = [e["t_ns"] for e in events if e["to_state"] == "armed"]
    log.t0_ns = armed[0] if armed else min(msgs[0]["t_ns"] for msgs in rows.values() if msgs)
    _attach_mission(log)
    return log


def _attach_mission(log: FlightLog) -> None:
    """The mission the flight flew, from the file's metadata (None if it flew none, or it is unreadable)."""
    ids = [r["mission_id"] for r in log.rows[MissionStatus.TOPIC] if r["mission_id"]]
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
    kind: str  # a key of PHASE_COLOURS
    start_s: float
    end_s: float
    distance_m: float = 0.0
    energy_mAh: float = 0.0
    z_min_m: float = math.nan
    z_max_m: float = math.nan

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


def _label(state: str, mission_state: str, leg: int, before: str | None) -> tuple[str, str] | None:
    """The phase (label, kind) of the session in `state` with the mission in `mission_state` on
    `leg`; None on the ground."""
    if state == "mission":
        named = {"idle": ("take-off", "take-off") if before is None else ("mission", "other"),
                 "climbing": ("take-off", "take-off"), "flying": (f"leg {leg + 1}: to waypoint {leg + 1}", "leg"),
                 "holding": (f"hold at waypoint {leg + 1}", "hold"), "paused": ("mission paused", "hold")}
        return named.get(mission_state, ("mission", "other"))
    if state == "holding":
        return ("take-off and hold", "take-off") if before is None else ("hold", "hold")
    return {"fault_recovery": ("fault recovery", "fault recovery"), "returning": ("return", "return"),
            "landing": ("landing", "landing"), "disconnected": ("link lost", "link lost")}.get(state)


def _marks(log: FlightLog) -> list[tuple[int, str, Any]]:
    """The session's transitions and the mission's progress, in time order."""
    marks: list[tuple[int, str, Any]] = [(e["t_ns"], "state", e["to_state"]) for e in log.rows[SessionEvent.TOPIC]
                                         if e["from_state"] != e["to_state"]]
    marks += [(m["t_ns"], "mission", (m["state"], m["leg"])) for m in log.rows[MissionStatus.TOPIC]]
    return sorted(marks, key=lambda m: m[0])


def phases(log: FlightLog) -> list[Phase]:
    """The flight cut where the session's state or the mission's leg and phase change."""
    out: list[Phase] = []
    state, mission, current = "", ("idle", 0), None
    last_s = float(log.t(FlightState.TOPIC)[-1])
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
    t = log.t(FlightState.TOPIC)
    inside = np.flatnonzero((t >= p.start_s) & (t <= p.end_s))
    if inside.size:
        lo, hi = max(int(inside[0]) - 1, 0), int(inside[-1]) + 1
        xyz = np.stack([log.col(FlightState.TOPIC, k)[lo:hi] for k in "xyz"], axis=1)
        p.distance_m = float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())
        z = xyz[1:, 2] if hi - lo > 1 else xyz[:, 2]
        p.z_min_m, p.z_max_m = float(z.min()), float(z.max())
    p.energy_mAh = used_mAh(log, p.end_s) - used_mAh(log, p.start_s)


def used_mAh(log: FlightLog, t_s: float) -> float:
    """Charge used since power-on at `t_s`, as the station counts it (0 without battery messages)."""
    if not log.rows[Battery.TOPIC]:
        return 0.0
    return float(np.interp(t_s, log.t(Battery.TOPIC), log.col(Battery.TOPIC, "used_mAh")))


@dataclass
class Summary:
    takeoff_s: float
    touchdown_s: float
    final_state: str
    reached: list[tuple[int, float, float]] = field(default_factory=list)  # waypoint (1-based), error m, at s
    faults: list[dict[str, Any]] = field(default_factory=list)
    energy_mAh: float = 0.0
    predicted_energy_mAh: float | None = None
    predicted_time_s: float | None = None

    @property
    def flight_time_s(self) -> float:
        return self.touchdown_s - self.takeoff_s


def summarise(log: FlightLog) -> Summary:
    """Take-off to touchdown, waypoints reached, faults, energy against the prediction."""
    events = log.rows[SessionEvent.TOPIC]
    rel = [((e["t_ns"] - log.t0_ns) / 1e9, e) for e in events if e["from_state"] != e["to_state"]]
    takeoff = next(t for t, e in rel if e["to_state"] in AIRBORNE_STATES)
    down = next(((t, e["to_state"]) for t, e in rel if t > takeoff and e["to_state"] in TOUCHDOWN_STATES), None)
    last_state = rel[-1][1]["to_state"] if rel else "unknown"
    end_s, final = down if down else (float(log.t(FlightState.TOPIC)[-1]), f"{last_state} (the log ends in flight)")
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
    for m in log.rows[MissionStatus.TOPIC]:
        if len(m["reached"]) > seen:
            out.append((m["leg"] + 1, float(m["reached"][-1]), (m["t_ns"] - log.t0_ns) / 1e9))
        seen = max(seen, len(m["reached"]))
    return out


def _faults(log: FlightLog) -> list[dict[str, Any]]:
    """Each detected rotor fault once, with how long after an injection (emulated vehicle) it came."""
    injected = [(e["t_ns"] - log.t0_ns) / 1e9 for e in log.rows[SessionEvent.TOPIC]
                if e["kind"] == "fault" and e["reason"].startswith("injected motor")]
    out: list[dict[str, Any]] = []
    for f in log.rows[FaultStatus.TOPIC]:
        key = (f["motor"], f["t_detect_s"])
        if f["detected"] and (not out or out[-1]["key"] != key):
            t_s = (f["t_ns"] - log.t0_ns) / 1e9
            before = [i for i in injected if i <= t_s]
            out.append({"key": key, "motor": f["motor"], "t_s": t_s, "confidence": f["confidence"],
                        "detector": f["detector"], "after_injection_s": t_s - before[-1] if before else None})
    return out


def _predict(log: FlightLog, s: Summary) -> None:
    """The pre-flight estimate the session made when the mission started (its energy profile, the
    charge then, from where the vehicle was), as /mission/status carried it."""
    made = next((m for m in log.rows[MissionStatus.TOPIC] if m.get("predicted_energy_mAh") is not None), None)
    if made is not None:
        s.predicted_energy_mAh, s.predicted_time_s = made["predicted_energy_mAh"], made["predicted_flight_time_s"]


# --- the plots ----------------------------------------------------------------------------------
def _thin(*arrays: np.ndarray) -> list[np.ndarray]:
    step = max(1, math.ceil(len(arrays[0]) / MAX_POINTS))
    return [a[::step] for a in arrays]


def _shade(ax: Any, ps: list[Phase], legend: bool = False) -> None:
    seen: set[str] = set()
    for p in ps:
        label = p.kind if legend and p.kind not in seen else None
        seen.add(p.kind)
        ax.axvspan(p.start_s, p.end_s, color=PHASE_COLOURS.get(p.kind, PHASE_COLOURS["other"]), alpha=0.45,
                   linewidth=0, label=label)


def _top_view(log: FlightLog, s: Summary) -> str:
    fig, ax = doc.new_figure(6.2, 5.4)
    x, y = _thin(log.col(FlightState.TOPIC, "x"), log.col(FlightState.TOPIC, "y"))
    m = log.mission
    if m is not None:
        lo, hi = m.geofence.min, m.geofence.max
        ax.add_patch(_rectangle(lo, hi))
        wx, wy = [w.x for w in m.waypoints], [w.y for w in m.waypoints]
        ax.plot(wx, wy, "--", color="#7f8c8d", linewidth=1, label="planned path")
        ax.scatter(wx, wy, s=90, color="#f1c40f", edgecolor="#7d6608", zorder=4, label="waypoints")
        for i, (a, b) in enumerate(zip(wx, wy, strict=True)):
            ax.annotate(str(i + 1), (a, b), xytext=(6, 6), textcoords="offset points", fontsize=10, weight="bold")
        ax.scatter([m.recovery[0]], [m.recovery[1]], marker="P", s=110, color="#27ae60", zorder=4,
                   label="recovery point")
    ax.plot(x, y, color=doc.OURS, linewidth=1.6, label="flown (estimate)")
    ax.scatter([x[0]], [y[0]], marker="o", s=50, color="#2c3e50", zorder=5, label="start")
    ax.scatter([x[-1]], [y[-1]], marker="s", s=50, color="#2c3e50", zorder=5, label="end")
    _mark_faults_xy(ax, log, s)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="lower left", framealpha=0.85)
    return doc.figure(fig, "Top view: the estimated trajectory, the waypoints (numbered), the geofence (red box) and "
                           "the recovery point")


def _rectangle(lo: Any, hi: Any) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, edgecolor=doc.PAPER, linewidth=1.5,
                     linestyle="-.", label="geofence")


def _mark_faults_xy(ax: Any, log: FlightLog, s: Summary) -> None:
    t = log.t(FlightState.TOPIC)
    for i, f in enumerate(s.faults):
        x = np.interp(f["t_s"], t, log.col(FlightState.TOPIC, "x"))
        y = np.interp(f["t_s"], t, log.col(FlightState.TOPIC, "y"))
        ax.scatter([x], [y], marker="X", s=140, color="#c0392b", zorder=6,
                   label="rotor fault detected" if i == 0 else None)


def _three_d(log: FlightLog) -> str:
    import mpl_toolkits.mplot3d  # type: ignore[import-untyped]  # noqa: F401  (registers the 3d projection)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.2, 5.4), dpi=doc.FIGURE_DPI, layout="constrained")
    ax: Any = fig.add_subplot(projection="3d")
    x, y, z = _thin(*(log.col(FlightState.TOPIC, k) for k in "xyz"))
    m = log.mission
    if m is not None:
        for a, b in _box_edges(m.geofence.min, m.geofence.max):
            ax.plot(*zip(a, b, strict=True), color=doc.PAPER, linewidth=0.8, linestyle="-.")
        ws = np.array([[w.x, w.y, w.z] for w in m.waypoints])
        ax.plot(ws[:, 0], ws[:, 1], ws[:, 2], "--", color="#7f8c8d", linewidth=1)
        ax.scatter(ws[:, 0], ws[:, 1], ws[:, 2], s=60, color="#f1c40f", edgecolor="#7d6608", depthshade=False)
        for i, w in enumerate(ws):
            ax.text(w[0], w[1], w[2] + 0.08, str(i + 1), fontsize=10, weight="bold")
    ax.plot(x, y, z, color=doc.OURS, linewidth=1.6)
    ax.plot(x, y, np.zeros_like(z), color="#bdc3c7", linewidth=0.8)  # its shadow on the floor
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=24, azim=-58)
    return doc.figure(fig, "3D trajectory with the waypoints and the geofence (its shadow on the floor in grey)")


def _box_edges(lo: Any, hi: Any) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    return [(a, b) for i, a in enumerate(corners) for b in corners[i + 1:]
            if sum(u != v for u, v in zip(a, b, strict=True)) == 1]


def _altitude(log: FlightLog, ps: list[Phase]) -> str:
    fig, ax = doc.new_figure(7.5, 4.0)
    _shade(ax, ps, legend=True)
    t, z, sep = _thin(log.t(FlightState.TOPIC), log.col(FlightState.TOPIC, "z"), log.col(FlightState.TOPIC, "sep"))
    if log.rows[Setpoint.TOPIC]:
        ts, target = _thin(log.t(Setpoint.TOPIC), log.col(Setpoint.TOPIC, "target", 2))
        ax.step(ts, target, where="post", color="#2c3e50", linestyle="--", linewidth=1.3, label="setpoint (target z)")
    ax.plot(t, sep, color="#e67e22", linewidth=2.6, alpha=0.8, label="separation (ToF, to what is below)")
    ax.plot(t, z, color=doc.OURS, linewidth=1.4, label="altitude z (estimate)")
    ax.set_xlabel("time since arming (s)")
    ax.set_ylabel("m")
    fig.legend(fontsize=8, loc="outside upper center", ncol=4)
    return doc.figure(fig, "Altitude and separation against the setpoint, over the flight's phases (the two are one "
                           "line over a flat floor)")


def _battery(log: FlightLog, ps: list[Phase]) -> str:
    fig, (ax1, ax2) = doc.new_figure(7.5, 4.6, rows=2)
    t = log.t(Battery.TOPIC)
    for ax in (ax1, ax2):
        _shade(ax, ps)
    ax1.plot(t, log.col(Battery.TOPIC, "vbat_v"), color="#8e44ad", linewidth=1.6, label="voltage")
    ax1.set_ylabel("V")
    charge = ax1.twinx()
    charge.plot(t, log.col(Battery.TOPIC, "charge_pct"), color="#7f8c8d", linewidth=1, linestyle=":",
                label="charge")
    charge.set_ylabel("charge (%)")
    ax1.legend(handles=ax1.get_lines() + charge.get_lines(), fontsize=8, loc="lower left")
    remaining_min = log.col(Battery.TOPIC, "remaining_s") / 60.0
    ax2.plot(t, remaining_min, color="#16a085", linewidth=1.6)
    ax2.set_ylabel("predicted remaining (min)")
    flying = np.zeros(t.shape, bool)
    for p in ps:
        flying |= (t >= p.start_s) & (t <= p.end_s)
    if np.isfinite(remaining_min[flying]).any():  # (on the ground it predicts hours: the axis is the flight's)
        ax2.set_ylim(0.0, 1.3 * float(np.nanpercentile(remaining_min[flying], 95)))
    ax2.set_xlabel("time since arming (s)")
    return doc.figure(fig, "Battery voltage and charge, and the remaining flight time the station predicted "
                           "(at the recent draw and the active duty cap)")


def _duty(log: FlightLog, ps: list[Phase]) -> str:
    fig, (ax1, ax2) = doc.new_figure(7.5, 4.6, rows=2)
    t = log.t(DutyCycle.TOPIC)
    for ax in (ax1, ax2):
        _shade(ax, ps)
    for i, colour in enumerate(doc.MOTOR_COLOURS):
        ax1.step(t, 100.0 * log.col(DutyCycle.TOPIC, "on_fraction_1s", i), where="post", color=colour,
                 linewidth=1.5, label=f"M{i + 1}")
        ax2.step(t, 100.0 * log.col(DutyCycle.TOPIC, "mean_pwm_1s", i) / PWM_MAX, where="post", color=colour,
                 linewidth=1.5)
    ax1.set_ylabel("on (% of ticks)")
    ax1.set_ylim(-3, 103)
    ax2.set_ylabel("mean PWM (%)")
    ax2.set_xlabel("time since arming (s)")
    ax1.legend(fontsize=8, ncol=4, loc="lower right")
    return doc.figure(fig, "Duty cycle per motor over each second: the share of ticks it ran, and its mean command")


def _fault_timeline(log: FlightLog, s: Summary) -> str:
    fig, (ax1, ax2) = doc.new_figure(7.5, 4.2, rows=2, height_ratios=(1, 3))
    _state_bands(ax1, log)
    if log.rows[FaultStatus.TOPIC]:
        t = log.t(FaultStatus.TOPIC)
        detected = log.col(FaultStatus.TOPIC, "detected")
        ax2.plot(t, log.col(FaultStatus.TOPIC, "confidence"), color="#c0392b", linewidth=1.4, label="confidence")
        ax2.fill_between(t, 0, detected, step="post", color="#f5b7b1", alpha=0.6, label="fault-tolerant mode")
    for number, e in _notable(log).items():
        t_s = (e["t_ns"] - log.t0_ns) / 1e9
        ax2.axvline(t_s, color="#2c3e50", linewidth=0.8, linestyle=":")
        ax2.text(t_s, 0.92 - 0.12 * ((number - 1) % 4), f" {number}", fontsize=8, weight="bold", color="#2c3e50")
    ax2.set_ylim(-0.03, 1.05)
    ax2.set_ylabel("fault monitor")
    ax2.set_xlabel("time since arming (s)")
    ax2.legend(fontsize=8, loc="upper left")
    n = len(s.faults)
    return doc.figure(fig, "Fault timeline: the session's states, the fault monitor's confidence and mode, and every "
                           f"fault, battery, geofence and link event, numbered as in the table of session events "
                           f"({n} rotor fault{'s' if n != 1 else ''})")


def _notable(log: FlightLog) -> dict[int, dict[str, Any]]:
    """The fault, battery, geofence, link and recorder events, numbered from 1 in time order."""
    notable = [e for e in log.rows[SessionEvent.TOPIC] if e["kind"] in NOTABLE_KINDS]
    return {i + 1: e for i, e in enumerate(notable)}


def _state_bands(ax: Any, log: FlightLog) -> None:
    spans: list[tuple[float, str]] = [((e["t_ns"] - log.t0_ns) / 1e9, e["to_state"])
                                      for e in log.rows[SessionEvent.TOPIC] if e["from_state"] != e["to_state"]]
    end = float(log.t(FlightState.TOPIC)[-1])
    for (t_a, state), (t_b, _) in zip(spans, [*spans[1:], (max(end, spans[-1][0]), "")], strict=True):
        ax.barh(0, t_b - t_a, left=t_a, height=0.8, color=STATE_COLOURS.get(state, "#eaeded"), edgecolor="white")
        if t_b - t_a > 0.06 * max(end, 1e-9):
            ax.text((t_a + t_b) / 2, 0, state.replace("_", " "), ha="center", va="center", fontsize=8)
    ax.set_yticks([])
    ax.set_ylabel("session")
    ax.grid(False)


def _link(log: FlightLog, ps: list[Phase]) -> str:
    fig, (ax1, ax2) = doc.new_figure(7.5, 4.2, rows=2)
    t = log.t(LinkHealth.TOPIC)
    for ax in (ax1, ax2):
        _shade(ax, ps)
    ax1.plot(t, log.col(LinkHealth.TOPIC, "rtt_ms"), color="#2980b9", marker=".", linewidth=1.4, label="round trip")
    ax1.set_ylabel("round trip (ms)")
    loss = ax1.twinx()
    loss.plot(t, log.col(LinkHealth.TOPIC, "loss_pct"), color="#c0392b", marker=".", linewidth=1.2, label="loss")
    loss.set_ylabel("loss (%)")
    loss.set_ylim(bottom=0)
    ax1.legend(handles=ax1.get_lines() + loss.get_lines(), fontsize=8, loc="upper left")
    ax2.plot(t, 100.0 * log.col(LinkHealth.TOPIC, "radio_share"), color="#27ae60", marker=".", linewidth=1.4)
    ax2.set_ylabel("radio share (%)")
    ax2.set_ylim(bottom=0)
    ax2.set_xlabel("time since arming (s)")
    return doc.figure(fig, "Link quality once a second: round trip and loss, and the share of the 250 kbps radio used")


# --- the page -----------------------------------------------------------------------------------
def _summary_table(log: FlightLog, s: Summary) -> str:
    n_wp = len(log.mission.waypoints) if log.mission else 0
    errors = [e for _, e, _ in s.reached]
    rows: list[tuple[str, Any]] = [
        ("mission", f"{_mission_name(log)} ({n_wp} waypoints)" if log.mission else "none (flown by hand)"),
        ("waypoints reached", f"{len(s.reached)} of {n_wp}" if log.mission else "-"),
        ("largest waypoint error (m)", round(max(errors), 3) if errors else None),
        ("flight time (s), take-off to touchdown", round(s.flight_time_s, 1)),
        ("predicted flight time (s)", s.predicted_time_s),
        ("energy used (mAh)", round(s.energy_mAh, 2)),
        ("predicted energy (mAh)", s.predicted_energy_mAh),
        ("energy against prediction", _ratio(s.energy_mAh, s.predicted_energy_mAh)),
        ("rotor faults", len(s.faults)),
        ("ended", s.final_state),
    ]
    rows += _battery_rows(log) + _link_rows(log)
    return doc.table([], rows)


def _mission_name(log: FlightLog) -> str:
    """The mission's name, and its id in the store where that differs."""
    name = log.mission.name if log.mission is not None else ""
    mid = log.mission_id or ""
    return f"{name} (id {mid})" if name and mid and name != mid else (name or mid or "-")


def _ratio(actual: float, predicted: float | None) -> str:
    if not predicted:
        return "-"
    return f"{100.0 * actual / predicted:.0f} % of the prediction ({actual - predicted:+.2f} mAh)"


def _battery_rows(log: FlightLog) -> list[tuple[str, Any]]:
    if not log.rows[Battery.TOPIC]:
        return [("battery", "no battery messages")]
    c, v = log.col(Battery.TOPIC, "charge_pct"), log.col(Battery.TOPIC, "vbat_v")
    return [("charge (%), first to last", f"{c[0]:.1f} -> {c[-1]:.1f}"),
            ("lowest voltage (V)", round(float(v.min()), 3)),
            ("battery state at the end", log.rows[Battery.TOPIC][-1]["state"])]


def _link_rows(log: FlightLog) -> list[tuple[str, Any]]:
    if not log.rows[LinkHealth.TOPIC]:
        return [("link", "no link messages")]
    rtt, loss = log.col(LinkHealth.TOPIC, "rtt_ms"), log.col(LinkHealth.TOPIC, "loss_pct")
    share = log.col(LinkHealth.TOPIC, "radio_share")
    return [("link loss (%), mean / worst", f"{np.nanmean(loss):.1f} / {np.nanmax(loss):.1f}"),
            ("round trip (ms), p50 / p95", f"{np.nanpercentile(rtt, 50):.1f} / {np.nanpercentile(rtt, 95):.1f}"),
            ("radio share (%), most", round(100.0 * float(np.nanmax(share)), 1))]


def _waypoint_table(log: FlightLog, s: Summary) -> str:
    if log.mission is None:
        return "<p>No mission was flown.</p>"
    at = {i: (e, t) for i, e, t in s.reached}
    rows = [(i + 1, w.x, w.y, w.z, w.hold_s, at[i + 1][0] if i + 1 in at else "not reached",
             round(at[i + 1][1], 1) if i + 1 in at else None) for i, w in enumerate(log.mission.waypoints)]
    header = ["waypoint", "x (m)", "y (m)", "z (m)", "hold (s)", "error on arrival (m)", "reached at (s)"]
    return doc.table(header, rows)


def _phase_table(ps: list[Phase]) -> str:
    rows = [(p.label, round(p.start_s, 1), round(p.duration_s, 1), round(p.distance_m, 2), round(p.energy_mAh, 2),
             f"{_m(p.z_min_m)} - {_m(p.z_max_m)}" if math.isfinite(p.z_min_m) else "-") for p in ps]
    return doc.table(["phase", "from (s)", "duration (s)", "distance (m)", "energy (mAh)", "altitude (m)"], rows)


def _m(v: float) -> str:
    return f"{v:.2f}".replace("-0.00", "0.00")


def _fault_table(s: Summary) -> str:
    if not s.faults:
        return "<p>No rotor fault was detected.</p>"
    rows = [(f["motor"], round(f["t_s"], 2), f["detector"], f["confidence"],
             None if f["after_injection_s"] is None else round(f["after_injection_s"], 3)) for f in s.faults]
    return doc.table(["motor", "detected at (s)", "detector", "confidence", "after the injection (s)"], rows)


def _event_table(log: FlightLog) -> str:
    number = {id(e): n for n, e in _notable(log).items()}
    rows = [(number.get(id(e), ""), round((e["t_ns"] - log.t0_ns) / 1e9, 2), e["kind"],
             f"{e['from_state']} -> {e['to_state']}" if e["from_state"] != e["to_state"] else e["to_state"],
             e["reason"], e["by"]) for e in log.rows[SessionEvent.TOPIC]]
    return doc.table(["#", "at (s)", "kind", "state", "what", "by"], rows)


def render(log: FlightLog) -> str:
    """The report page of a flight already read."""
    ps = phases(log)
    s = summarise(log)
    plots = [_top_view(log, s), _three_d(log), _altitude(log, ps), _battery(log, ps), _duty(log, ps),
             _fault_timeline(log, s), _link(log, ps)]
    station = log.metadata.get("station", {})
    link = log.metadata.get("link", {})
    subtitle = (f"{log.path.name} - beavis-gs {station.get('version', '?')} - link {link.get('uri', '?')}"
                f"{' (emulated vehicle)' if link.get('emulated') == 'true' else ''} - times in s since arming")
    sections = [
        doc.section("Summary", f'<div class="grid"><div>{_summary_table(log, s)}</div>'
                               f"<div>{_waypoint_table(log, s)}<h2 style=\"margin-top:14px\">Rotor faults</h2>"
                               f"{_fault_table(s)}</div></div>"),
        doc.section("Phases", _phase_table(ps)),
        doc.section("Plots", f'<div class="grid">{"".join(plots)}</div>'),
        doc.section("Session events", _event_table(log)),
    ]
    title = _mission_name(log) if log.mission is not None else log.path.stem
    return doc.page(f"Flight report: {title}", subtitle, sections)


def flight_report(path: str | Path) -> str:
    """The flight in the MCAP log at `path` as one self-contained HTML page; LogError if the file
    is not an MCAP log or holds no flight."""
    return render(read_flight(Path(path)))


def report_name(path: Path) -> Path:
    """Where `logs report` writes by default: beside the log, `<stem>.report.html`."""
    return path.with_name(path.stem + ".report.html")
