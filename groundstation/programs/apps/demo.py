"""`beavis-gs demo`: one simulated BEAVIS takes off, flies five waypoints through the service's own
mission executor, lands, and reports (lockstep simulation, no link)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from groundstation.core.mission.model import Mission
from groundstation.programs.apps.progress_bar import progress_bar
from groundstation.programs.lockstep.campaigns.common import gusty
from groundstation.programs.lockstep.harness import fly_mission
from protocols.json_types import JsonObject

# x, y, z (m), heading (deg, None = free), hold (s), speed (m/s)
DEMO_WAYPOINTS = (
    (1.5, 0.0, 1.5, 0.0, 2.0, 0.4),
    (1.5, 1.5, 1.8, 90.0, 2.0, 0.4),
    (0.0, 1.5, 1.2, None, 2.0, 0.5),
    (-1.0, 0.0, 1.5, 180.0, 2.0, 0.4),
    (0.0, 0.0, 1.0, 0.0, 3.0, 0.3),
)
REACH_M = 0.15
TIMEOUT_S = 240.0
DEMO_MISSION = Mission.model_validate(
    {
        "name": "demo",
        "geofence": {"min": [-3, -3, 0], "max": [3, 3, 3]},
        "recovery": [0, 0, 1.0],
        "acceptance_radius_m": REACH_M,
        "waypoints": [
            {"x": x, "y": y, "z": z, "heading_deg": h, "hold_s": hold, "speed_mps": v}
            for x, y, z, h, hold, v in DEMO_WAYPOINTS
        ],
    }
)


def _report(summary: JsonObject, errors: dict[int, float]) -> str:
    lines = ["BEAVIS simulated mission (emulated vehicle, lockstep)", ""]
    for i, w in enumerate(DEMO_MISSION.waypoints):
        err = f"{errors[i]:.3f} m" if i in errors else "not reached"
        heading = "free" if w.heading_deg is None else f"{w.heading_deg:.0f} deg"
        lines.append(f"  waypoint {i + 1}: ({w.x:+.1f}, {w.y:+.1f}, {w.z:.1f}) m  heading {heading}  -> {err}")
    lines += [
        "",
        f"  completed: {'yes' if summary['completed'] else 'NO'}   flight time {summary['flight_time_s']} s   "
        f"energy {summary['energy_mAh']} mAh   touchdown {summary['touchdown_mps']} m/s",
    ]
    return "\n".join(lines)


def fly_demo(seed: int = 0, wind_mps: float = 0.5, progress: Callable[[float], None] | None = None) -> JsonObject:
    errors: dict[int, float] = {}  # waypoint index -> true distance from it on arrival

    def reached(event: str, true_pos: np.ndarray) -> None:
        i = int(event.rsplit(" ", 1)[1]) - 1
        w = DEMO_MISSION.waypoints[i]
        errors[i] = math.dist(true_pos, (w.x, w.y, w.z))

    run = fly_mission(
        DEMO_MISSION, seed=seed, wind=gusty(wind_mps), timeout_s=TIMEOUT_S, on_event=reached, progress=progress
    )
    summary: JsonObject = {
        "completed": run.landed and len(errors) == len(DEMO_WAYPOINTS),
        "waypoints_reached": len(errors),
        "waypoints": len(DEMO_WAYPOINTS),
        "max_waypoint_error_m": round(max(errors.values()), 3) if errors else None,
        "flight_time_s": round(run.flight_time_s, 1),
        "energy_mAh": round(run.used_mAh, 2),
        "battery_v": round(run.battery_v, 3),
        "faults": [{"motor": m, "t_s": t} for m, t in run.faults],
        "touchdown_mps": round(run.touchdown_mps, 2),
        "wind_mps": wind_mps,
    }
    summary["report"] = _report(summary, errors)
    return summary


def run_demo(seed: int = 0, wind_mps: float = 0.5) -> JsonObject:
    """`fly_demo` with its progress as a bar on stderr."""
    progress, close = progress_bar("flying")
    try:
        return fly_demo(seed=seed, wind_mps=wind_mps, progress=progress)
    finally:
        close()
