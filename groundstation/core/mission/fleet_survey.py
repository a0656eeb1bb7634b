"""A survey flown by several vehicles: its polygon split across the transects into one strip per
vehicle of equal flying time, each strip a survey of its own with the parent's transect direction,
and each vehicle's part a mission of its own that climbs where the vehicle stands, flies to its
strip's first transect, waits there for the others, flies its strip and goes home (its own
recovery point, not the parent's: three balloons landing on one spot would meet). The strips
are swept the same way, from the low side, and begun together (`synchronised`), so vehicles
flying at once keep about a strip's width apart; the separation is checked on the planned
tracks before any starts (service/api/fleet_survey.py) and held live as for any mission.

The strip is cut from the polygon in the transects' frame by two half-planes (Sutherland and
Hodgman's clipping, which a convex clip region allows for any simple polygon); a strip of a
concave polygon that falls apart into pieces is refused, naming the part."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from pydantic import ValidationError

from groundstation.core.mission.energy import EnergyProfile, leg_time_s
from groundstation.core.mission.model import Mission, MissionError, PartOf, Waypoint
from groundstation.core.mission.separation import planned
from groundstation.core.mission.survey import Survey, Vec2, crossings, expand, spacing_m, transect_angle_rad
from protocols.status import RoofOutline

CUT_GAP_M = 1e-4  # each strip ends this far short of a cut, so that no transect falls on its edge


def survey_time_s(s: Survey, profile: EnergyProfile | None = None) -> float:
    """How long its legs take, the turns between them included, as the energy estimate times them."""
    p = profile or EnergyProfile()
    legs = expand(s).legs
    t = sum(leg_time_s(math.dist(a, b), s.speed_mps, p.brake_accel_mps2) for a, b in legs)
    return t + sum(leg_time_s(math.dist(a[1], b[0]), s.speed_mps, p.brake_accel_mps2)
                   for a, b in zip(legs, legs[1:], strict=False))


def _clip(poly: np.ndarray, axis_value: float, keep_above: bool) -> np.ndarray:
    """The part of `poly` (in the transects' frame) at or above (below) y' = axis_value."""
    out: list[np.ndarray] = []
    inside = (poly[:, 1] >= axis_value) if keep_above else (poly[:, 1] <= axis_value)
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        ia, ib = inside[i], inside[(i + 1) % len(poly)]
        if ia:
            out.append(a)
        if ia != ib:
            t = (axis_value - a[1]) / (b[1] - a[1])
            out.append(a + t * (b - a))
    return np.array(out) if out else np.zeros((0, 2))


def _local(s: Survey) -> tuple[float, np.ndarray, np.ndarray]:
    """The transects' heading, the rotation from the room into their frame (x' along them), and
    the polygon in that frame."""
    heading = transect_angle_rad(s)
    c, si = math.cos(heading), math.sin(heading)
    to_local = np.array([[c, si], [-si, c]])
    return heading, to_local, np.asarray(s.polygon, dtype=float) @ to_local.T


def _strip(s: Survey, lo: float, hi: float) -> Survey | None:
    """The survey over the polygon between y' = lo and hi (the transects' frame), or None: nothing there."""
    heading, to_local, poly = _local(s)
    part = _clip(_clip(poly, lo, keep_above=True), hi, keep_above=False)
    if len(part) < 3 or hi - lo < 1e-6:
        return None
    corners: list[Vec2] = [(round(float(x), 4), round(float(y), 4)) for x, y in part @ to_local]
    return s.model_copy(update={"polygon": Survey.model_validate({**s.model_dump(), "polygon": corners}).polygon,
                                "angle_deg": round(math.degrees(heading), 4)})


def split(s: Survey, k: int, profile: EnergyProfile | None = None) -> list[Survey]:
    """`s` as k strips across its transects, from its low side up, each flown in about the same
    time; MissionError when a strip is not one simple piece. The cuts fall midway between two of
    the whole's transects, so each strip flies as many transects as the whole has in it, no more
    (a cut anywhere else would add one), and the parts together image what the whole would."""
    if k < 1:
        raise MissionError(f"a survey splits into 1 or more parts, not {k}")
    if k == 1:
        return [s]
    p = profile or EnergyProfile()
    spacing = spacing_m(s)[0]
    _, _, poly = _local(s)
    lo, hi = float(poly[:, 1].min()), float(poly[:, 1].max())
    lines = max(1, math.ceil((hi - lo) / spacing))
    if lines < k:
        raise MissionError(f"the survey is {lines} transect(s) across: too narrow for {k} parts")
    first = (lo + hi) / 2.0 - (lines - 1) * spacing / 2.0
    at = first + spacing * np.arange(lines)
    each = [sum(leg_time_s(b - a, s.speed_mps, p.brake_accel_mps2) for a, b in zip(xs[::2], xs[1::2], strict=False))
            + leg_time_s(spacing, s.speed_mps, p.brake_accel_mps2) for xs in (crossings(poly, y) for y in at)]
    done = np.cumsum(each)
    # Each cut after the line where the time flown so far comes nearest its share (one line at least each).
    ends: list[int] = []
    for i in range(1, k):
        j = int(np.argmin(np.abs(done - done[-1] * i / k)))
        ends.append(min(max(j, ends[-1] + 1 if ends else 0), lines - 1 - (k - i)))
    edges = [lo, *((at[j] + at[j + 1]) / 2.0 for j in ends), hi]
    parts = []
    for i in range(k):
        a = edges[i] + (CUT_GAP_M if i > 0 else 0.0)  # (a hair inside each cut: no line counted twice)
        b = edges[i + 1] - (CUT_GAP_M if i < k - 1 else 0.0)
        try:
            part = _strip(s, a, b)
        except ValidationError as exc:
            raise MissionError(f"part {i + 1} of the survey is not one piece of the polygon "
                               f"({exc.errors()[0]['msg']}): split it by hand") from None
        if part is None:
            raise MissionError(f"part {i + 1} of the survey holds no polygon")
        parts.append(part)
    return parts


def part_missions(mission: Mission, run_id: str, homes: list[tuple[str, tuple[float, float]]],
                  profile: EnergyProfile | None = None) -> list[Mission]:
    """The mission of each vehicle (id, where it stands) flying its part of `mission`'s one survey,
    the strips given to the vehicles in the order they stand across the transects (no two cross
    each other's way out). MissionError names what cannot be split."""
    if len(mission.surveys) != 1:
        raise MissionError(f"a fleet survey flies a mission with one survey item, and this one has "
                           f"{len(mission.surveys)}")
    survey = mission.surveys[0]
    parts = split(survey, len(homes), profile)
    heading = transect_angle_rad(survey)
    across = np.array([-math.sin(heading), math.cos(heading)])
    order = sorted(homes, key=lambda h: float(np.dot(h[1], across)))
    out = []
    for i, ((vehicle, (x, y)), part) in enumerate(zip(order, parts, strict=True)):
        climb = Waypoint(x=x, y=y, z=part.separation_m, speed_mps=part.speed_mps)
        (x0, y0), _ = expand(part).legs[0]
        begin = Waypoint(x=x0, y=y0, z=part.separation_m, speed_mps=part.speed_mps, follow_terrain=True)
        try:
            out.append(Mission(
                name=f"{mission.name or 'survey'} · part {i + 1}/{len(parts)} ({vehicle})"[:120],
                geofence=mission.geofence, recovery=(x, y, mission.recovery[2]), waypoints=[climb, begin],
                surveys=[part.model_copy(update={"after_waypoint": 2})], on_complete=mission.on_complete,
                acceptance_radius_m=mission.acceptance_radius_m, fault_recovery=mission.fault_recovery,
                part_of=PartOf(mission_id=run_id, vehicle=vehicle, part=i + 1, of=len(parts))))
        except ValidationError as exc:
            first = exc.errors()[0]
            raise MissionError(f"{vehicle}'s part: {'.'.join(str(p) for p in first['loc'])}: {first['msg']}") from None
    return out


WAIT = 1  # the waypoint a part waits at for the others: its strip's first transect's start


def waiting(part: Mission, hold_s: float) -> Mission:
    """The part, waiting `hold_s` at its strip's start before it flies it."""
    wait = part.waypoints[WAIT].model_copy(update={"hold_s": round(hold_s, 1)})
    return part.model_copy(update={"waypoints": [*part.waypoints[:WAIT], wait, *part.waypoints[WAIT + 1:]]})


def synchronised(parts: list[Mission], here: Mapping[str, tuple[float, float, float]],
                 profile: EnergyProfile | None = None, roofs: Sequence[RoofOutline] = ()) -> list[Mission]:
    """The parts, each flown from where its vehicle is (`here`, by id), each waiting at its strip's
    start for the one that gets to its own last, so that all begin their strips at once."""
    arrive = [planned(part.model_copy(update={"surveys": [], "waypoints": part.waypoints[:WAIT + 1],
                                              "on_complete": "hold"}), here[_whose(part)], profile=profile,
                      roofs=roofs).t_s[-1] for part in parts]
    last = max(arrive)
    return [waiting(part, float(last - t)) for part, t in zip(parts, arrive, strict=True)]


def _whose(part: Mission) -> str:
    if part.part_of is None:
        raise MissionError(f"mission {part.name!r} is no fleet survey's part")
    return part.part_of.vehicle
