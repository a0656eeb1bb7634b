"""The flight report: one flight's log as a single self-contained HTML page (plots inline as SVG,
no script, nothing fetched), for the person who flew it and whoever they send it to.

It shows the trajectory from above and in 3D with the waypoints and the geofence; altitude and
separation against the setpoint; battery voltage and the predicted remaining time; each motor's
duty cycle; the faults on a timeline; the link's quality; the flight's phases and its summary
(groundstation/adapters/recorder/flight_log.py reads them); a survey's thermal map, coverage and roof table
(groundstation/adapters/recorder/survey.py maps them); a tracking flight's errors over time and their CDFs
beside the paper's; built of groundstation/core/report_page.py's parts.
matplotlib is imported only when a report is drawn: importing this module does not load it."""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.adapters.recorder.check import LogError
from groundstation.adapters.recorder.flight_log import FlightLog, Phase, Summary, phases, read_flight, summarise
from groundstation.adapters.recorder.survey import map_flight, products
from groundstation.core import report_page as doc
from groundstation.core.mapping.products import ROOF_COLUMNS
from groundstation.core.tracking.follow import errors
from protocols.messages import (
    Battery,
    Detections,
    DutyCycle,
    FaultStatus,
    FlightState,
    LinkHealth,
    SessionEvent,
    Setpoint,
)
from protocols.states import EventKind, SessionState
from protocols.telemetry import PWM_MAX

MAX_POINTS = 3000  # per line drawn: a long flight is thinned, never its phases' figures
PHASE_COLOURS = {"take-off": "#f5cba7", "leg": "#aed6f1", "hold": "#d5f5e3", "fault recovery": "#f5b7b1",
                 "return": "#d7bde2", "landing": "#fad7a0", "link lost": "#d5d8dc", "other": "#eaeded"}
S = SessionState
STATE_COLOURS = {S.ARMED: "#d5d8dc", S.HOLDING: "#82e0aa", S.MISSION: "#5dade2", S.RETURNING: "#af7ac5",
                 S.FAULT_RECOVERY: "#ec7063", S.LANDING: "#f5b041", S.LANDED: "#abb2b9", S.DISCONNECTED: "#566573",
                 S.EMERGENCY_STOPPED: "#922b21", S.DISARMED: "#abb2b9"}
NOTABLE_KINDS = frozenset({EventKind.FAULT, EventKind.BATTERY, EventKind.GEOFENCE, EventKind.LINK, EventKind.RECORDER})

Axes = Any  # matplotlib's axes (Any: matplotlib is imported only when a report is drawn)


# --- the plots ----------------------------------------------------------------------------------
def _thin(*arrays: np.ndarray) -> list[np.ndarray]:
    step = max(1, math.ceil(len(arrays[0]) / MAX_POINTS))
    return [a[::step] for a in arrays]


def _shade(ax: Axes, ps: list[Phase], legend: bool = False) -> None:
    seen: set[str] = set()
    for p in ps:
        label = p.kind if legend and p.kind not in seen else None
        seen.add(p.kind)
        ax.axvspan(p.start_s, p.end_s, color=PHASE_COLOURS.get(p.kind, PHASE_COLOURS["other"]), alpha=0.45,
                   linewidth=0, label=label)


def _top_view(log: FlightLog, s: Summary) -> str:
    fig, ax = doc.new_figure(6.2, 5.4)
    x, y = _thin(log.values(FlightState, lambda m: m.x), log.values(FlightState, lambda m: m.y))
    m = log.mission
    if m is not None:
        lo, hi = m.geofence.min, m.geofence.max
        ax.add_patch(_rectangle(lo, hi))
        route = m.route()
        wx, wy = [w.x for w in route], [w.y for w in route]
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
    doc.top_view(ax, 7)
    return doc.figure(fig, "Top view: the estimated trajectory, the waypoints (numbered), the geofence (red box) and "
                           "the recovery point")


def _rectangle(lo: Any, hi: Any) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, edgecolor=doc.PAPER, linewidth=1.5,
                     linestyle="-.", label="geofence")


def _mark_faults_xy(ax: Axes, log: FlightLog, s: Summary) -> None:
    t = log.t(FlightState)
    for i, f in enumerate(s.faults):
        x = np.interp(f["t_s"], t, log.values(FlightState, lambda m: m.x))
        y = np.interp(f["t_s"], t, log.values(FlightState, lambda m: m.y))
        ax.scatter([x], [y], marker="X", s=140, color="#c0392b", zorder=6,
                   label="rotor fault detected" if i == 0 else None)


def _three_d(log: FlightLog) -> str:
    import mpl_toolkits.mplot3d  # type: ignore[import-untyped]  # noqa: F401  (registers the 3d projection)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.2, 5.4), dpi=doc.FIGURE_DPI, layout="constrained")
    ax: Axes = fig.add_subplot(projection="3d")
    x, y, z = _thin(log.values(FlightState, lambda s: s.x), log.values(FlightState, lambda s: s.y),
                    log.values(FlightState, lambda s: s.z))
    m = log.mission
    if m is not None:
        for a, b in _box_edges(m.geofence.min, m.geofence.max):
            ax.plot(*zip(a, b, strict=True), color=doc.PAPER, linewidth=0.8, linestyle="-.")
        ws = np.array([[w.x, w.y, w.z] for w in m.route()])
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
    t, z, sep = _thin(log.t(FlightState), log.values(FlightState, lambda s: s.z),
                      log.values(FlightState, lambda s: s.sep))
    if log.of(Setpoint):
        ts, target = _thin(log.t(Setpoint), log.values(Setpoint, lambda m: m.target[2]))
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
    t = log.t(Battery)
    for ax in (ax1, ax2):
        _shade(ax, ps)
    ax1.plot(t, log.values(Battery, lambda m: m.vbat_v), color="#8e44ad", linewidth=1.6, label="voltage")
    ax1.set_ylabel("V")
    charge = ax1.twinx()
    charge.plot(t, log.values(Battery, lambda m: m.charge_pct), color="#7f8c8d", linewidth=1, linestyle=":",
                label="charge")
    charge.set_ylabel("charge (%)")
    ax1.legend(handles=ax1.get_lines() + charge.get_lines(), fontsize=8, loc="lower left")
    remaining_min = log.values(Battery, lambda m: m.remaining_s) / 60.0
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
    t = log.t(DutyCycle)
    for ax in (ax1, ax2):
        _shade(ax, ps)
    on = np.array([d.on_fraction_1s for d in log.of(DutyCycle)], dtype=float).reshape(-1, 4)
    pwm = np.array([d.mean_pwm_1s for d in log.of(DutyCycle)], dtype=float).reshape(-1, 4)
    for i, colour in enumerate(doc.MOTOR_COLOURS):
        ax1.step(t, 100.0 * on[:, i], where="post", color=colour, linewidth=1.5, label=f"M{i + 1}")
        ax2.step(t, 100.0 * pwm[:, i] / PWM_MAX, where="post", color=colour, linewidth=1.5)
    ax1.set_ylabel("on (% of ticks)")
    ax1.set_ylim(-3, 103)
    ax2.set_ylabel("mean PWM (%)")
    ax2.set_xlabel("time since arming (s)")
    ax1.legend(fontsize=8, ncol=4, loc="lower right")
    return doc.figure(fig, "Duty cycle per motor over each second: the share of ticks it ran, and its mean command")


def _fault_timeline(log: FlightLog, s: Summary) -> str:
    fig, (ax1, ax2) = doc.new_figure(7.5, 4.2, rows=2, height_ratios=(1, 3))
    _state_bands(ax1, log)
    if log.of(FaultStatus):
        t = log.t(FaultStatus)
        detected = log.values(FaultStatus, lambda m: m.detected)
        ax2.plot(t, log.values(FaultStatus, lambda m: m.confidence), color="#c0392b", linewidth=1.4, label="confidence")
        ax2.fill_between(t, 0, detected, step="post", color="#f5b7b1", alpha=0.6, label="fault-tolerant mode")
    for number, e in _notable(log).items():
        t_s = (e.t_ns - log.t0_ns) / 1e9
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


def _notable(log: FlightLog) -> dict[int, SessionEvent]:
    """The fault, battery, geofence, link and recorder events, numbered from 1 in time order."""
    notable = [e for e in log.of(SessionEvent) if e.kind in NOTABLE_KINDS]
    return {i + 1: e for i, e in enumerate(notable)}


def _state_bands(ax: Axes, log: FlightLog) -> None:
    spans = [((e.t_ns - log.t0_ns) / 1e9, e.to_state) for e in log.of(SessionEvent) if e.from_state != e.to_state]
    end = float(log.t(FlightState)[-1])
    ends = [t for t, _ in spans[1:]] + [max(end, spans[-1][0])]
    for (t_a, state), t_b in zip(spans, ends, strict=True):
        ax.barh(0, t_b - t_a, left=t_a, height=0.8, color=STATE_COLOURS.get(state, "#eaeded"), edgecolor="white")
        if t_b - t_a > 0.06 * max(end, 1e-9):
            ax.text((t_a + t_b) / 2, 0, state.replace("_", " "), ha="center", va="center", fontsize=8)
    ax.set_yticks([])
    ax.set_ylabel("session")
    ax.grid(False)


def _link(log: FlightLog, ps: list[Phase]) -> str:
    fig, (ax1, ax2) = doc.new_figure(7.5, 4.2, rows=2)
    t = log.t(LinkHealth)
    for ax in (ax1, ax2):
        _shade(ax, ps)
    ax1.plot(t, log.values(LinkHealth, lambda h: h.rtt_ms), color="#2980b9", marker=".", linewidth=1.4,
             label="round trip")
    ax1.set_ylabel("round trip (ms)")
    loss = ax1.twinx()
    loss.plot(t, log.values(LinkHealth, lambda m: m.loss_pct), color="#c0392b", marker=".", linewidth=1.2, label="loss")
    loss.set_ylabel("loss (%)")
    loss.set_ylim(bottom=0)
    ax1.legend(handles=ax1.get_lines() + loss.get_lines(), fontsize=8, loc="upper left")
    ax2.plot(t, 100.0 * log.values(LinkHealth, lambda m: m.radio_share), color="#27ae60", marker=".", linewidth=1.4)
    ax2.set_ylabel("radio share (%)")
    ax2.set_ylim(bottom=0)
    ax2.set_xlabel("time since arming (s)")
    return doc.figure(fig, "Link quality once a second: round trip and loss, and the share of the 250 kbps radio used")


# --- the page -----------------------------------------------------------------------------------
def _summary_table(log: FlightLog, s: Summary) -> str:
    n_wp = len(log.mission.route()) if log.mission else 0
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
    if not log.of(Battery):
        return [("battery", "no battery messages")]
    c, v = log.values(Battery, lambda m: m.charge_pct), log.values(Battery, lambda m: m.vbat_v)
    return [("charge (%), first to last", f"{c[0]:.1f} -> {c[-1]:.1f}"),
            ("lowest voltage (V)", round(float(v.min()), 3)),
            ("battery state at the end", log.of(Battery)[-1].state)]


def _link_rows(log: FlightLog) -> list[tuple[str, Any]]:
    if not log.of(LinkHealth):
        return [("link", "no link messages")]
    rtt, loss = log.values(LinkHealth, lambda m: m.rtt_ms), log.values(LinkHealth, lambda m: m.loss_pct)
    share = log.values(LinkHealth, lambda m: m.radio_share)
    return [("link loss (%), mean / worst", f"{np.nanmean(loss):.1f} / {np.nanmax(loss):.1f}"),
            ("round trip (ms), p50 / p95", f"{np.nanpercentile(rtt, 50):.1f} / {np.nanpercentile(rtt, 95):.1f}"),
            ("radio share (%), most", round(100.0 * float(np.nanmax(share)), 1))]


def _waypoint_table(log: FlightLog, s: Summary) -> str:
    if log.mission is None:
        return "<p>No mission was flown.</p>"
    at = {i: (e, t) for i, e, t in s.reached}
    rows = [(i + 1, w.x, w.y, w.z, w.hold_s, at[i + 1][0] if i + 1 in at else "not reached",
             round(at[i + 1][1], 1) if i + 1 in at else None) for i, w in enumerate(log.mission.route())]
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
    rows = [(number.get(id(e), ""), round((e.t_ns - log.t0_ns) / 1e9, 2), str(e.kind),
             f"{e.from_state} -> {e.to_state}" if e.from_state != e.to_state else str(e.to_state),
             e.reason, e.by) for e in log.of(SessionEvent)]
    return doc.table(["#", "at (s)", "kind", "state", "what", "by"], rows)


def _survey(log: FlightLog) -> str:
    """The survey's thermal map (a PNG inline: nothing is fetched), its coverage and the roof table."""
    try:
        result = map_flight(log)
    except LogError as exc:
        return f"<p>{html.escape(str(exc).replace(str(log.path.parent) + '/', ''))}</p>"
    png = base64.b64encode(products(result)["thermal_map.png"]).decode()
    found = result.roofs.roofs
    head = (f"<p>{result.mapper.frames_placed} thermal frames mapped; {result.coverage_pct} % of the "
            f"{result.surveyed_m2} m2 surveyed imaged; {len(found)} roof(s) found in the height map.</p>")
    rows = [[get(r) for _, _, get in ROOF_COLUMNS] for r in found]
    header = [f"{name} ({unit})" if unit else name for name, unit, _ in ROOF_COLUMNS]
    return (f'{head}<div class="grid"><figure><img alt="the thermal map, the roofs found outlined" '
            f'style="max-width:100%" src="data:image/png;base64,{png}"><figcaption>The thermal map: each frame '
            "projected from its pose onto the height map, the roofs found outlined and numbered</figcaption>"
            f"</figure><div>{doc.table(header, rows)}</div></div>")


def _tracked(log: FlightLog) -> bool:
    return any(e.to_state == SessionState.TRACKING for e in log.of(SessionEvent))


def tracking_errors(log: FlightLog) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """While tracking, each frame whose target was detected in it: its time, and the paper's lateral
    and height errors (the target's centre from the frame's, % of the frame's width and height)."""
    t, lateral, height = [], [], []
    for d in log.of(Detections):
        if d.target_id is None or d.target_id not in d.track_id:
            continue
        i = d.track_id.index(d.target_id)
        if d.track_unseen_s[i] > 0:
            continue
        box = (d.track_x0[i], d.track_y0[i], d.track_x1[i], d.track_y1[i])
        lat, hgt = errors(box, d.width, d.height)
        t.append((d.t_ns - log.t0_ns) / 1e9)
        lateral.append(100 * lat)
        height.append(100 * hgt)
    return np.array(t), np.array(lateral), np.array(height)


def _tracking(log: FlightLog) -> str:
    """The tracking errors over time and their CDFs beside the paper's (Fig. 14: 90 % within 12.5 %
    lateral and 21 % height)."""
    t, lateral, height = tracking_errors(log)
    if not len(t):
        return "<p>No frame with the target detected while tracking.</p>"
    fig, ax = doc.new_figure(7.5, 3.6)
    ax.plot(t, lateral, color=doc.OURS, linewidth=1.2, label="lateral (% of the frame's width, right +)")
    ax.plot(t, height, color="#e67e22", linewidth=1.2, label="height (% of the frame's height, up +)")
    ax.axhline(0.0, color="#999999", linewidth=0.8)
    ax.set_xlabel("time since arming (s)")
    ax.set_ylabel("% of the frame")
    fig.legend(fontsize=8, loc="outside upper center", ncol=2)
    over_time = doc.figure(fig, "The target's centre from the frame's centre, frame by frame while tracking")
    cdfs = []
    for name, values, paper in (("lateral", lateral, 12.5), ("height", height, 21.0)):
        fig, ax = doc.new_figure(3.8, 3.2)
        doc.cdf(ax, list(np.abs(values)), len(values), f"ours ({len(values)} frames)", doc.OURS)
        doc.mark_paper(ax, paper, 0.9, f"paper: 90 % within {paper:g} %")
        ax.set_xlabel(f"{name} error (% of the frame)")
        ax.set_ylabel("share of frames")
        ax.legend(fontsize=8, loc="lower right")
        cdfs.append(doc.figure(fig, f"CDF of the {name} error, beside the paper's 90th percentile"))
    rows = [("frames with the target detected", len(t)),
            ("lateral error p90 (%)", round(float(np.percentile(np.abs(lateral), 90)), 1)),
            ("height error p90 (%)", round(float(np.percentile(np.abs(height), 90)), 1))]
    return f'{over_time}<div class="grid">{"".join(cdfs)}<div>{doc.table([], rows)}</div></div>'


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
        *([doc.section("Survey", _survey(log))] if log.mission is not None and log.mission.surveys else []),
        *([doc.section("Tracking", _tracking(log))] if _tracked(log) else []),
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
