"""The separation between a fleet's vehicles, planned: where a vehicle will be from now on (its
mission's legs timed as the energy estimate times them, or held where it is), and the first time
and place two such tracks come closer than the minimum separation. A mission that would is refused
before it starts, naming both vehicles, the place and the time, as QGroundControl's plan checks
refuse a plan before upload; the flight itself keeps its distance live (the later one waits)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from groundstation.core.mission.energy import EnergyProfile, floor_m, leg_time_s
from groundstation.core.mission.model import RETURN_SPEED_MPS, Mission
from protocols.world import RoofOutline

SEPARATION_MARGIN_M = 0.4  # between two balloons' skins, for the estimates' errors and a gust
ON_THE_FLOOR_M = 0.1  # a vehicle this low takes off straight up before its first leg
STEP_S = 0.25  # the tracks compared this often: a vehicle at 0.5 m/s moves 12.5 cm between samples

Vec3 = tuple[float, float, float]


def min_separation_m(balloon_diameter_m: float) -> float:
    """The default: one balloon's diameter between their centres, and the margin."""
    return balloon_diameter_m + SEPARATION_MARGIN_M


@dataclass(frozen=True)
class Track:
    """Where a vehicle will be: positions (m, the world's frame) at times (s from now), held at the
    last one after its end."""

    t_s: np.ndarray
    pos: np.ndarray  # (k, 3)

    def at(self, t: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(t, self.t_s, self.pos[:, k]) for k in range(3)], axis=1)


def held(position: Sequence[float]) -> Track:
    """A vehicle staying where it is (on the ground, or holding in the air)."""
    return Track(np.zeros(1), np.array([position[:3]], dtype=float))


def planned(mission: Mission, start: Vec3, from_leg: int = 0, profile: EnergyProfile | None = None,
            roofs: Sequence[RoofOutline] = ()) -> Track:
    """A mission flown from `start` (a vehicle on the floor climbs first) from its leg `from_leg`
    of `Mission.route()`: each leg at its speed, each hold held, then its `on_complete`."""
    p = profile or EnergyProfile()
    route = mission.route()[from_leg:]
    points: list[Vec3] = [start]
    times = [0.0]

    def go(to: Vec3, speed_mps: float) -> None:
        here = points[-1]
        lateral, dz = math.dist(here[:2], to[:2]), abs(to[2] - here[2])
        times.append(times[-1] + max(leg_time_s(lateral, speed_mps, p.brake_accel_mps2),
                                     leg_time_s(dz, p.climb_speed_mps, p.brake_accel_mps2)))
        points.append(to)

    if route and start[2] < ON_THE_FLOOR_M < route[0].z:  # (take-off: up where it stands)
        go((start[0], start[1], route[0].z), p.climb_speed_mps)
    for w in route:
        floor = float(floor_m(roofs, np.array([w.x]), np.array([w.y]))[0]) if w.follow_terrain else 0.0
        go((w.x, w.y, w.z + floor), w.speed_mps)
        if w.hold_s > 0:
            times.append(times[-1] + w.hold_s)
            points.append(points[-1])
    if mission.on_complete == "return":
        go((mission.recovery[0], mission.recovery[1], points[-1][2]), RETURN_SPEED_MPS)
    if mission.on_complete != "hold":
        go((points[-1][0], points[-1][1], 0.0), p.climb_speed_mps)
    return Track(np.array(times), np.array(points, dtype=float))


@dataclass(frozen=True)
class Conflict:
    """Two tracks closer than the separation: first at `t_s` from now, the vehicles at `a` and `b`."""

    t_s: float
    a: np.ndarray
    b: np.ndarray
    distance_m: float

    def says(self, name_a: str, name_b: str, min_m: float) -> str:
        ax, ay, az = self.a
        bx, by, bz = self.b
        return (f"{name_a} and {name_b} would pass {self.distance_m:.2f} m apart (at least {min_m:.2f} m) "
                f"{self.t_s:.0f} s after the start: {name_a} at ({ax:.1f}, {ay:.1f}, {az:.1f}) m, "
                f"{name_b} at ({bx:.1f}, {by:.1f}, {bz:.1f}) m")


def first_conflict(a: Track, b: Track, min_m: float, horizon_s: float = math.inf) -> Conflict | None:
    """Where and when the two tracks first come within `min_m` of each other (within `horizon_s`
    from now), else None."""
    end = min(max(float(a.t_s[-1]), float(b.t_s[-1])), horizon_s)
    t = np.arange(0.0, end + STEP_S, STEP_S)
    pa, pb = a.at(t), b.at(t)
    d = np.linalg.norm(pa - pb, axis=1)
    close = np.flatnonzero(d < min_m)
    if close.size == 0:
        return None
    k = int(close[0])
    return Conflict(float(t[k]), pa[k], pb[k], float(d[k]))
