"""The terminal demo: one simulated BEAVIS takes off, flies five waypoints, lands, and reports."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from firmware_bridge.plant import Plant
from groundstation.flight.controller import Mode
from groundstation.flight.core import FlightCore
from groundstation.sim.campaigns import gusty
from groundstation.sim.harness import run
from groundstation.sim.scenario import CALIBRATE_S, take_off_at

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


class Route:
    """Flies the waypoints in order: reach (estimate within REACH_M), hold, next; then land."""

    def __init__(self, core: FlightCore, waypoints: tuple = DEMO_WAYPOINTS) -> None:
        self.core = core
        self.wps = waypoints
        self.index = 0
        self.arrived_at: float | None = None
        self.errors: list[float] = []
        self.done_s: float | None = None
        self.started = False

    def tick(self, t: float, plant: Plant) -> None:
        sp, s = self.core.setpoints, self.core.state
        take_off_at(self.core, t, self.wps[0][2])
        if t < CALIBRATE_S + 4.0 or self.done_s is not None:
            return
        if self.index >= len(self.wps):
            if sp.mode[0] != Mode.DESCEND:
                sp.mode[0] = Mode.DESCEND
            elif plant.on_ground[0]:
                self.done_s = t
            return
        x, y, z, heading, hold, speed = self.wps[self.index]
        sp.mode[0] = Mode.GOTO
        sp.target[0] = (x, y, z)
        sp.speed[0] = speed
        sp.heading_free[0] = heading is None
        sp.yaw[0] = np.radians(heading or 0.0)
        if self.arrived_at is None and np.linalg.norm(np.array([s.x[0], s.y[0], s.z[0]]) - (x, y, z)) < REACH_M:
            self.arrived_at = t
            self.errors.append(float(np.linalg.norm(plant.pos[0] - (x, y, z))))
        if self.arrived_at is not None and t - self.arrived_at >= hold:
            self.index += 1
            self.arrived_at = None


def fly_demo(seed: int = 0, wind_mps: float = 0.5, progress: Callable[[float], None] | None = None) -> dict:
    plant = Plant(1, seed=seed, wind=gusty(wind_mps))
    core = FlightCore(1, seed=seed)
    route = Route(core)
    run(plant, core, TIMEOUT_S, lambda t, p, c: route.tick(t, p), progress)
    reached = len(route.errors)
    energy_mah = float(plant.battery.used_ah[0] * 1000.0)
    flight_s = (route.done_s or plant.t) - CALIBRATE_S
    summary = {
        "completed": route.done_s is not None and reached == len(route.wps),
        "waypoints_reached": reached,
        "waypoints": len(route.wps),
        "max_waypoint_error_m": round(max(route.errors), 3) if route.errors else None,
        "flight_time_s": round(flight_s, 1),
        "energy_mAh": round(energy_mah, 2),
        "battery_v": round(float(plant.battery.voltage_v[0]), 3),
        "faults": [] if not core.faults.detected[0] else [{"motor": int(core.faults.motor[0]) + 1, "t_s": float(core.faults.t_detect[0])}],
        "touchdown_mps": round(float(plant.touchdown_speed_mps[0]), 2),
        "wind_mps": wind_mps,
    }
    lines = ["BEAVIS simulated mission (emulated vehicle, lockstep)", ""]
    for i, wp in enumerate(route.wps):
        err = f"{route.errors[i]:.3f} m" if i < reached else "not reached"
        lines.append(f"  waypoint {i + 1}: ({wp[0]:+.1f}, {wp[1]:+.1f}, {wp[2]:.1f}) m  heading {'free' if wp[3] is None else f'{wp[3]:.0f} deg'}  -> {err}")
    lines += [
        "",
        f"  completed: {'yes' if summary['completed'] else 'NO'}   flight time {summary['flight_time_s']} s   "
        f"energy {summary['energy_mAh']} mAh   touchdown {summary['touchdown_mps']} m/s",
    ]
    summary["report"] = "\n".join(lines)
    return summary
