"""Energy: what the station assumes about the vehicle's power, the current a motor command draws,
and the pre-flight estimate of the time and charge a mission needs.

The Crazyflie measures its battery voltage but not its current, so the station estimates the
current from the motor commands it sends (a motor's draw goes with its duty cubed); the battery
meter (session/battery.py) counts charge with the same model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from groundstation.core.flight.nominal import wrap
from groundstation.core.mission.model import RETURN_SPEED_MPS, Mission
from protocols.status import RoofOutline
from protocols.telemetry import PWM_MAX
from protocols.world import covers


@dataclass(frozen=True)
class EnergyProfile:
    """What the station assumes about the vehicle's power (a 300 mAh 1S cell, coreless motors)."""

    capacity_mAh: float = 300.0
    base_current_a: float = 0.024  # board, sensors and radio at 100 Hz telemetry
    motor_current_full_a: float = 2.14  # one motor at full PWM (draw ~ duty^3, motor datasheet fit)
    internal_resistance_ohm: float = 0.2
    low_pct: float = 20.0  # -> return to the recovery point
    critical_pct: float = 8.0  # -> descend and disarm
    # The mission model: the controller's own setpoint speeds, and coefficients fitted (non-negative
    # least squares) to lockstep flights of 40 random missions, hover measured on a 60 s hold
    # (`campaign energy` reports how well they predict, docs/BENCHMARKS.md).
    climb_speed_mps: float = 0.6
    descend_speed_mps: float = 0.3
    brake_accel_mps2: float = 0.3
    travel_time_factor: float = 0.668  # the vehicle is within the acceptance radius before the setpoint stops
    rest_time_factor: float = 0.694  # duty-capped rest: it coasts on towards the waypoint
    waypoint_s: float = 1.454
    turn_s_per_rad: float = 0.643
    vertical_s_per_m: float = 0.692
    hover_motor_current_a: float = 0.727  # all four motors holding at the default 1 g net weight
    capped_hold_saving: float = 0.27  # a capped-off second of hold saves this share of its draw
    waypoint_As: float = 3.18  # arriving: braking and settling
    turn_As_per_rad: float = 4.28
    climb_As_per_m: float = 7.48
    lateral_As_per_m: float = 1.26
    # A survey's terrain-following legs, fitted (non-negative least squares) to lockstep surveys of
    # 20 random blocks (`campaign thermal`, seeds 0-19) and checked on others (`campaign energy`):
    # the legs at their setpoint speed, and each metre the floor steps up or down under them (the
    # vehicle climbs onto a roof at full thrust, overshoots and settles, and sinks off it).
    survey_time_factor: float = 0.835
    survey_current_a: float = 0.499  # the motors over a second of survey leg, as planned
    terrain_s_per_m: float = 1.383
    terrain_climb_As_per_m: float = 18.45


def motor_current_a(pwm: np.ndarray, profile: EnergyProfile) -> float:
    frac = np.clip(np.asarray(pwm, dtype=float) / PWM_MAX, 0.0, 1.0)
    return float(profile.motor_current_full_a * np.sum(frac**3))


@dataclass(frozen=True)
class EnergyEstimate:
    flight_time_s: float
    energy_mAh: float
    mean_duty_pct: float
    available_mAh: float
    battery_time_s: float  # how long the charge above the low threshold lasts at this mission's mean draw
    feasible: bool
    message: str
    frames: int = 0  # the thermal frames its surveys are planned to take (one a trigger distance)


def leg_time_s(dist: float, speed: float, accel: float) -> float:
    """A setpoint that moves at `speed` and plans to stop with `accel` (the controller's carrot)."""
    if dist <= 0.0:
        return 0.0
    if dist >= speed * speed / (2.0 * accel):
        return dist / speed + speed / (2.0 * accel)
    return math.sqrt(2.0 * dist / accel)


TERRAIN_STEP_M = 0.05  # the floor sampled this often along a terrain-following leg


def floor_m(roofs: Sequence[RoofOutline], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The known roofs' heights under the points (the floor's 0 elsewhere)."""
    h = np.zeros_like(x)
    for r in roofs:
        h = np.where(covers(r.corners, x, y), np.maximum(h, r.height_m), h)
    return h


def _terrain_m(roofs: Sequence[RoofOutline], a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """The climbs and descents (m) of a vehicle holding its separation over the known roofs from a
    to b, the floor's steps between a and b included (not those into a or out of b)."""
    if not roofs:
        return 0.0, 0.0
    k = max(2, math.ceil(math.dist(a, b) / TERRAIN_STEP_M) + 1)
    steps = np.diff(floor_m(roofs, np.linspace(a[0], b[0], k), np.linspace(a[1], b[1], k)))
    return float(steps[steps > 0].sum()), float(-steps[steps < 0].sum())


def mission_features(mission: Mission, profile: EnergyProfile | None = None,
                     start: tuple[float, float, float] = (0.0, 0.0, 0.0),
                     roofs: Sequence[RoofOutline] = ()) -> dict[str, float]:
    """What a mission's time and energy depend on: the setpoint's travel time with the motors
    running, the extra time the duty caps add, holds, turns, climbs and descents, waypoints; and,
    over the known `roofs`, a terrain-following leg's climbs onto them and descents off them."""
    p = profile or EnergyProfile()
    f = dict.fromkeys(("travel_s", "rest_s", "hold_on_s", "hold_s", "hold_equiv_s", "turn_rad", "climb_m", "descent_m",
                       "waypoints", "lateral_m", "survey_s", "terrain_climb_m", "terrain_descent_m"), 0.0)
    route = mission.route()
    wp0 = route[0]
    f["travel_s"] += leg_time_s(wp0.z - start[2], p.climb_speed_mps, p.brake_accel_mps2)
    f["climb_m"] += max(0.0, wp0.z - start[2])
    pos, yaw = (start[0], start[1], wp0.z), 0.0
    for w in route:
        cap = w.duty_cap_pct / 100.0
        lateral = math.hypot(w.x - pos[0], w.y - pos[1])
        dz = w.z - pos[2]
        if w.follow_terrain:  # (z: above whatever is below, and pos: as high over the floor)
            up, down = _terrain_m(roofs, pos[:2], (w.x, w.y))
            f["terrain_climb_m"] += up
            f["terrain_descent_m"] += down
        t_on = max(
            leg_time_s(lateral, w.speed_mps, p.brake_accel_mps2),
            leg_time_s(abs(dz), p.climb_speed_mps, p.brake_accel_mps2),
        )
        f["survey_s" if w.follow_terrain else "travel_s"] += t_on
        f["rest_s"] += t_on * (1.0 / cap - 1.0)
        f["hold_s"] += w.hold_s
        f["hold_on_s"] += w.hold_s * cap
        f["hold_equiv_s"] += w.hold_s * (1.0 - p.capped_hold_saving * (1.0 - cap))
        f["climb_m"] += max(0.0, dz)
        f["descent_m"] += max(0.0, -dz)
        f["lateral_m"] += lateral
        f["waypoints"] += 1.0
        if w.heading_deg is not None:
            f["turn_rad"] += abs(float(wrap(math.radians(w.heading_deg) - yaw)))
            yaw = math.radians(w.heading_deg)
        pos = (w.x, w.y, w.z)
    if mission.on_complete == "return":
        back = math.dist(pos[:2], mission.recovery[:2])
        f["travel_s"] += leg_time_s(back, RETURN_SPEED_MPS, p.brake_accel_mps2)
        f["lateral_m"] += back
        f["waypoints"] += 1.0
        pos = mission.recovery
    f["land_m"] = pos[2] if mission.on_complete != "hold" else 0.0
    return f


def estimate_mission(mission: Mission, charge_pct: float, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
                     profile: EnergyProfile | None = None, roofs: Sequence[RoofOutline] = ()) -> EnergyEstimate:
    """Time and energy to fly the mission from `start` (on the floor) to its end, landing included,
    against the charge left above the low-battery threshold; a survey's climbs over the known
    `roofs` (the world the station was given) counted."""
    p = profile or EnergyProfile()
    f = mission_features(mission, p, start, roofs)
    land_s = f["land_m"] / p.descend_speed_mps
    total_s = (
        p.travel_time_factor * (f["travel_s"] + land_s)
        + p.rest_time_factor * f["rest_s"]
        + f["hold_s"]
        + p.waypoint_s * f["waypoints"]
        + p.turn_s_per_rad * f["turn_rad"]
        + p.vertical_s_per_m * (f["climb_m"] + f["descent_m"])
        + p.survey_time_factor * f["survey_s"]
        + p.terrain_s_per_m * (f["terrain_climb_m"] + f["terrain_descent_m"])
    )
    on_s = f["travel_s"] + land_s + f["hold_equiv_s"]
    motor_as = (
        p.hover_motor_current_a * on_s
        + p.waypoint_As * f["waypoints"]
        + p.turn_As_per_rad * f["turn_rad"]
        + p.climb_As_per_m * f["climb_m"]
        + p.lateral_As_per_m * f["lateral_m"]
        + p.survey_current_a * f["survey_s"]
        + p.terrain_climb_As_per_m * f["terrain_climb_m"]
    )
    energy = (motor_as + total_s * p.base_current_a) / 3.6
    # A mission that would reach the low threshold would be cut short by the return failsafe.
    available = max(0.0, charge_pct - p.low_pct) / 100.0 * p.capacity_mAh
    draw_a = 3.6 * energy / total_s if total_s > 0 else p.base_current_a
    battery_s = 3.6 * available / draw_a
    duty = 100.0 * min(1.0, (f["travel_s"] + f["survey_s"] + land_s + f["hold_on_s"]) / total_s) if total_s > 0 else 0.0
    msg = (
        f"needs about {total_s / 60:.1f} min and {energy:.0f} mAh at {duty:.0f}% mean duty; the battery holds about "
        f"{battery_s / 60:.1f} min ({available:.0f} mAh above the {p.low_pct:.0f}% low-battery return)"
    )
    frames = mission.frames()
    if frames:
        msg += f"; its surveys take {frames} frames"
    return EnergyEstimate(round(total_s, 1), round(energy, 2), round(duty, 1), round(available, 1), round(battery_s, 1),
                          energy <= available, msg, frames)
