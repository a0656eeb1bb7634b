"""The fleet summary: the flights of a fleet's vehicles (one log each, flown together) as one
self-contained HTML page, as the flight report is one flight's: a row per vehicle (its mission or
part of a fleet survey, flight time, energy against the prediction, waypoints, faults and how it
ended), every track from above in its vehicle's colour, and a fleet survey's merged thermal and
height maps and roof table, saying whose parts were not flown to the end. Each vehicle's own
report has the rest."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from groundstation.adapters.recorder.check import LogError
from groundstation.adapters.recorder.flight_log import TOUCHDOWN_STATES, FlightLog, read_flight, summarise
from groundstation.adapters.recorder.survey import map_flights, products
from groundstation.core import report_page as doc
from groundstation.core.mapping.products import ROOF_COLUMNS
from protocols.messages import FlightState

HEADER = ("vehicle", "mission", "flight time (s)", "energy (mAh)", "predicted (mAh)", "waypoints reached",
          "rotor faults", "ended")


def _vehicle(log: FlightLog, k: int) -> tuple[str, str]:
    """The vehicle a log names (its id and colour), or the k-th's place in the list (and
    matplotlib's k-th colour)."""
    v = log.metadata.get("vehicle", {})
    return v.get("id", f"flight {k + 1}"), v.get("colour", f"C{k % 10}")


def _mission(log: FlightLog) -> str:
    m = log.mission
    if m is None:
        return "none (flown by hand)"
    if m.part_of is not None:
        return f"part {m.part_of.part} of {m.part_of.of} of fleet survey {m.part_of.mission_id}"
    return m.name or (log.mission_id or "-")


def _landed(final_state: str) -> bool:
    return final_state in {str(s) for s in TOUCHDOWN_STATES}


def _rows(logs: Sequence[FlightLog]) -> tuple[list[list[Any]], list[str]]:
    """A row per flight, and the vehicles whose flight did not end on the ground."""
    rows, lost = [], []
    for k, log in enumerate(logs):
        s = summarise(log)
        vehicle = _vehicle(log, k)[0]
        n_wp = len(log.mission.route()) if log.mission else 0
        rows.append([vehicle, _mission(log), round(s.flight_time_s, 1), round(s.energy_mAh, 2),
                     s.predicted_energy_mAh, f"{len(s.reached)} of {n_wp}" if log.mission else "-", len(s.faults),
                     s.final_state])
        if not _landed(s.final_state):
            lost.append(vehicle)
    return rows, lost


def _tracks(logs: Sequence[FlightLog]) -> str:
    fig, ax = doc.new_figure(6.6, 5.6)
    for k, log in enumerate(logs):
        vehicle, colour = _vehicle(log, k)
        x, y = log.values(FlightState, lambda m: m.x), log.values(FlightState, lambda m: m.y)
        if log.mission is not None:
            route = log.mission.route()
            ax.plot([w.x for w in route], [w.y for w in route], "--", color=colour, linewidth=0.9, alpha=0.6)
        ax.plot(x, y, color=colour, linewidth=1.6, label=vehicle)
        if len(x):
            ax.scatter([x[0]], [y[0]], marker="o", s=40, color=colour, edgecolor="#2c3e50", zorder=5)
            ax.annotate(vehicle, (x[0], y[0]), xytext=(6, -12), textcoords="offset points", fontsize=9,
                        weight="bold", color=colour)
    doc.top_view(ax, 8)
    return doc.figure(fig, "Top view: each vehicle's estimated track in its colour from its start (dot), its "
                           "mission's path dashed")


def _survey(logs: Sequence[FlightLog], lost: list[str]) -> str:
    """The merged map of the flights' thermal frames, and which parts were left short."""
    try:
        result = map_flights(list(logs))
    except LogError as exc:
        return f"<p>{html.escape(str(exc))}</p>"
    made = products(result)
    thermal, heights = (base64.b64encode(made[name]).decode() for name in ("thermal_map.png", "height_map.png"))
    found = result.roofs.roofs
    short = (f" The flights of {', '.join(lost)} did not end on the ground: their strips are mapped as far as "
             "they were flown, and the rest of each is left empty." if lost else "")
    head = (f"<p>{result.mapper.frames_placed} thermal frames of {len(logs)} vehicles mapped into one map; "
            f"{result.coverage_pct} % of the {result.surveyed_m2} m2 surveyed imaged; {len(found)} roof(s) found."
            f"{html.escape(short)}</p>")
    rows = [[get(r) for _, _, get in ROOF_COLUMNS] for r in found]
    header = [f"{name} ({unit})" if unit else name for name, unit, _ in ROOF_COLUMNS]
    return (f'{head}<div class="grid"><figure><img alt="the merged thermal map" style="max-width:100%" '
            f'src="data:image/png;base64,{thermal}"><figcaption>The fleet\'s thermal map: every vehicle\'s frames, '
            "each placed from its own vehicle's poses</figcaption></figure>"
            f'<figure><img alt="the merged height map" style="max-width:100%" src="data:image/png;base64,{heights}">'
            "<figcaption>The fleet's height map, from every vehicle's range finder</figcaption></figure>"
            f"<div>{doc.table(header, rows)}</div></div>")


def render_fleet(logs: Sequence[FlightLog]) -> str:
    """The summary page of flights already read."""
    rows, lost = _rows(logs)
    vehicles = f"{len(logs)} vehicle" + ("" if len(logs) == 1 else "s")
    total = ["fleet", vehicles, max(r[2] for r in rows), round(sum(r[3] for r in rows), 2),
             None, "-", sum(r[6] for r in rows), f"{len(logs) - len(lost)} of {len(logs)} on the ground"]
    sections = [doc.section("Vehicles", doc.table(HEADER, [*rows, total])),
                doc.section("Tracks", _tracks(logs))]
    if any(log.mission is not None and (log.mission.surveys or log.mission.part_of) for log in logs):
        sections.append(doc.section("Survey", _survey(logs, lost)))
    names = ", ".join(log.path.name for log in logs)
    return doc.page(f"Fleet summary: {vehicles}", f"{names} - each vehicle's own report has the rest",
                    sections)


def fleet_report(paths: Sequence[Path]) -> str:
    """The fleet summary of the flight logs at `paths`; LogError naming a file that is not a
    flight log, or one given twice."""
    if len(set(map(Path.resolve, paths))) != len(paths):
        raise LogError("a log is given twice: a fleet summary takes each vehicle's flight once")
    return render_fleet([read_flight(Path(p)) for p in paths])


def fleet_report_name(paths: Sequence[Path]) -> Path:
    """Where `logs report` writes several logs' summary by default: beside the first,
    `<stem>.fleet.html`."""
    return paths[0].with_name(paths[0].stem + ".fleet.html")
