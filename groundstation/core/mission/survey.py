"""A survey item: a polygon on the floor to be imaged by the downward thermal camera from a constant
separation above whatever is below, and its expansion into transects (legs) and the positions of
the frames along them from the camera's footprint at that separation, as QGroundControl's Survey
item does (its CameraCalc: transect spacing from the side footprint and overlap, trigger distance
from the front footprint and overlap). QGC plans convex polygons only; here a concave one is
covered too, each transect split where it leaves the polygon.

The camera flies with its rows along the transect (the vehicle's nose along the leg), so the
front footprint is the camera's along-rows field of view and the side footprint its wider
across-rows one. Validation is pydantic's, as the mission file's: an error names the field.
(`Mission.route` flies the legs; the legs' ends are its waypoints.)
(The polygon's area and crossings are a few lines of numpy: a polygon of at most 100 corners does
not need shapely's GEOS.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from protocols.appchannel import THERMAL_FOV_DEG
from protocols.telemetry import TOF_MAX_M
from protocols.world import covers

Vec2 = tuple[float, float]
OVERLAP_MAX_PCT = 85.0  # QGC's own ceiling: beyond it a survey is all turns
SEPARATION_MIN_M = 0.3  # clear of a roof's edge at the ToF's near end (0.1 m)
MAP_CELLS_MAX = 4_000_000  # 100 m x 100 m at 5 cm: a map past this is a mistake, not a survey


class Survey(BaseModel):
    """The survey item of a mission file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    polygon: list[Vec2] = Field(min_length=3, max_length=100, description="its corners on the floor (m), in order")
    separation_m: float = Field(default=0.75, ge=SEPARATION_MIN_M, lt=TOF_MAX_M,
                                description="held above whatever is below (the ToF), within its range")
    side_overlap_pct: float = Field(default=70.0, ge=0.0, le=OVERLAP_MAX_PCT)
    front_overlap_pct: float = Field(default=70.0, ge=0.0, le=OVERLAP_MAX_PCT)
    angle_deg: float | None = Field(default=None, ge=-180.0, le=180.0,
                                    description="the transects' direction from +x; null: along the longest edge")
    speed_mps: float = Field(default=0.3, gt=0.0, le=1.0)
    cell_m: float = Field(default=0.05, ge=0.01, le=1.0, description="the map's cell")
    after_waypoint: int = Field(default=0, ge=0, description="flown after this many of the mission's waypoints")

    @field_validator("polygon")
    @classmethod
    def _simple(cls, polygon: list[Vec2]) -> list[Vec2]:
        polygon = distinct_corners(polygon)
        if len(polygon) < 3:
            raise ValueError(f"the polygon has {len(polygon)} distinct corners: it needs at least 3")
        crossing = self_intersection(polygon)
        if crossing is not None:
            i, j = crossing
            raise ValueError(f"the polygon crosses itself: edge {i + 1} meets edge {j + 1}")
        if abs(area_m2(polygon)) < 1e-6:
            raise ValueError("the polygon encloses no area")
        return polygon


def distinct_corners(polygon: list[Vec2]) -> list[Vec2]:
    """The polygon without a corner repeated next to itself, the last one repeating the first
    included (the closed ring that GeoJSON and most exporters write): the same outline."""
    out: list[Vec2] = []
    for corner in polygon:
        if not out or tuple(corner) != tuple(out[-1]):
            out.append((float(corner[0]), float(corner[1])))
    while len(out) > 1 and out[-1] == out[0]:
        out.pop()
    return out


def area_m2(polygon: list[Vec2]) -> float:
    """The signed area (the shoelace formula): positive when the corners go anticlockwise."""
    p = np.asarray(polygon)
    x, y = p[:, 0], p[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) / 2.0


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _segments_meet(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True

    def on(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float) -> bool:  # c on segment ab, collinear
        return d == 0 and min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])

    return on(q1, q2, p1, d1) or on(q1, q2, p2, d2) or on(p1, p2, q1, d3) or on(p1, p2, q2, d4)


def self_intersection(polygon: list[Vec2]) -> tuple[int, int] | None:
    """Two edges (0-based, edge i from corner i to i + 1) that meet other than at their shared
    corner, or None for a simple polygon."""
    p = np.asarray(polygon, dtype=float)
    n = len(p)
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # (neighbours share a corner)
            if _segments_meet(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]):
                return i, j
    return None


def map_area(surveys: Sequence[Survey]) -> tuple[Vec2, Vec2, float]:
    """The floor the surveys' maps cover (lower-left, upper-right corner) and their cell: the
    polygons' box and half the widest footprint round it (what the frames see beyond the edges)."""
    pts = np.array([p for s in surveys for p in s.polygon], dtype=float)
    margin = max(footprint_m(s.separation_m)[1] for s in surveys) / 2.0
    (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
    return (float(x0) - margin, float(y0) - margin), (float(x1) + margin, float(y1) + margin), surveys[0].cell_m


def map_cells(surveys: Sequence[Survey]) -> int:
    """How many cells the surveys' maps take (as mapping/grid.py's `Grid.around` counts them)."""
    (x0, y0), (x1, y1), cell = map_area(surveys)
    return max(1, math.ceil((x1 - x0) / cell)) * max(1, math.ceil((y1 - y0) / cell))


def footprint_m(separation_m: float) -> tuple[float, float]:
    """The camera's footprint on a flat surface `separation_m` below: (front, side), along its
    rows (the direction of flight) and across them."""
    along, across = (2.0 * separation_m * math.tan(math.radians(fov / 2.0)) for fov in THERMAL_FOV_DEG)
    return along, across


def spacing_m(s: Survey) -> tuple[float, float]:
    """(the distance between transects, between frames along one), as QGC's CameraCalc has them."""
    front, side = footprint_m(s.separation_m)
    return side * (100.0 - s.side_overlap_pct) / 100.0, front * (100.0 - s.front_overlap_pct) / 100.0


def transect_angle_rad(s: Survey) -> float:
    """The transects' direction: the survey's, or its polygon's longest edge's."""
    if s.angle_deg is not None:
        return math.radians(s.angle_deg)
    p = np.asarray(s.polygon, dtype=float)
    edges = np.roll(p, -1, axis=0) - p
    dx, dy = edges[int(np.argmax(np.hypot(edges[:, 0], edges[:, 1])))]
    return math.atan2(dy, dx)


@dataclass(frozen=True)
class SurveyPlan:
    """A survey expanded: the legs in the order flown, each (start, end) on the floor (m), and the
    frame positions along them, both in the room's frame; the transects' heading."""

    legs: tuple[tuple[Vec2, Vec2], ...]
    frames: tuple[Vec2, ...]
    heading_rad: float
    spacing_m: float
    trigger_m: float


def crossings(poly: np.ndarray, y: float) -> list[float]:
    """Where the horizontal line at `y` crosses the polygon's edges, sorted (half-open edges, so a
    corner on the line counts once)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    xs = []
    for (x0, y0), (x1, y1) in zip(a, b, strict=True):
        if (y0 <= y < y1) or (y1 <= y < y0):
            xs.append(x0 + (y - y0) * (x1 - x0) / (y1 - y0))
    return sorted(xs)


def expand(s: Survey) -> SurveyPlan:
    """The transects across the polygon, `spacing` apart and centred on it, each split into the
    stretches inside the polygon, flown back and forth; a frame every trigger distance along each
    stretch, its ends included."""
    spacing, trigger = spacing_m(s)
    heading = transect_angle_rad(s)
    c, si = math.cos(heading), math.sin(heading)
    to_local = np.array([[c, si], [-si, c]])  # room -> transect frame (x' along the transects)
    poly = np.asarray(s.polygon, dtype=float) @ to_local.T
    lo, hi = float(poly[:, 1].min()), float(poly[:, 1].max())
    lines = max(1, math.ceil((hi - lo) / spacing))
    first = (lo + hi) / 2.0 - (lines - 1) * spacing / 2.0
    legs: list[tuple[np.ndarray, np.ndarray]] = []
    frames: list[np.ndarray] = []
    for k in range(lines):
        y = first + k * spacing
        xs = crossings(poly, y)
        stretches = [(xs[i], xs[i + 1]) for i in range(0, len(xs) - 1, 2) if xs[i + 1] > xs[i]]
        if k % 2:
            stretches = [(b, a) for a, b in reversed(stretches)]
        for x0, x1 in stretches:
            n = max(1, math.ceil(abs(x1 - x0) / trigger))
            along = np.linspace(x0, x1, n + 1)
            legs.append((np.array([x0, y]), np.array([x1, y])))
            frames.extend(np.column_stack([along, np.full_like(along, y)]))
    to_room = to_local.T

    def room(p: np.ndarray) -> Vec2:
        x, y = to_room @ p
        return round(float(x), 4), round(float(y), 4)

    return SurveyPlan(legs=tuple((room(a), room(b)) for a, b in legs), frames=tuple(room(f) for f in frames),
                      heading_rad=heading, spacing_m=spacing, trigger_m=trigger)


def planned_coverage_pct(s: Survey, plan: SurveyPlan, step_m: float = 0.1) -> float:
    """The share of the polygon some planned frame's footprint holds (on a flat floor at the
    survey's separation), sampled every `step_m`: what the planner shows beside the energy check."""
    p = np.asarray(s.polygon, dtype=float)
    xs, ys = np.meshgrid(np.arange(p[:, 0].min(), p[:, 0].max(), step_m) + step_m / 2,
                         np.arange(p[:, 1].min(), p[:, 1].max(), step_m) + step_m / 2)
    inside = covers(s.polygon, xs, ys)
    pts = np.column_stack([xs[inside], ys[inside]])
    if not len(pts):
        return 0.0
    front, side = footprint_m(s.separation_m)
    c, si = math.cos(plan.heading_rad), math.sin(plan.heading_rad)
    seen = np.zeros(len(pts), bool)
    for fx, fy in plan.frames:
        d = pts - (fx, fy)
        seen |= (np.abs(d @ (c, si)) <= front / 2) & (np.abs(d @ (-si, c)) <= side / 2)
    return round(100.0 * float(seen.mean()), 1)


def footprint_corners(x: float, y: float, heading_rad: float, separation_m: float) -> np.ndarray:
    """The four corners (m) of the frame's footprint taken at (x, y) with that heading."""
    front, side = footprint_m(separation_m)
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * (front / 2, side / 2)
    return np.column_stack([x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]])


CLEARANCE_M = 0.2  # a survey's separation must top the tallest roof near it by this much (the body and its motors)
BESIDE_M = 0.3  # a roof this near the polygon is flown beside (the balloon's radius)


def taller_roof(s: Survey, roofs: Sequence[tuple[str, Sequence[Vec2], float]]) -> str | None:
    """Why the survey cannot be flown over these known roofs (name, corners, height), or None: a
    roof under or beside its polygon stands within CLEARANCE_M of its separation. The ToF looks
    straight down, so the vehicle, holding the separation over the ground, would fly into the
    roof's side."""
    for name, corners, height in sorted(roofs, key=lambda r: -r[2]):
        if height > s.separation_m - CLEARANCE_M and _apart_m(s.polygon, corners) <= BESIDE_M:
            return (f"roof {name or '?'} ({height:g} m) stands within {CLEARANCE_M} m of the survey's "
                    f"{s.separation_m:g} m separation: holding it over the ground, the vehicle would fly into "
                    f"the roof's side (the ToF looks straight down); survey at {height + CLEARANCE_M:.2f} m or more")
    return None


def _apart_m(a: Sequence[Vec2], b: Sequence[Vec2]) -> float:
    """How far apart two polygons are on the floor (0 where they overlap or touch): their outlines,
    not their bounding boxes, so a roof in a concave polygon's notch is as far as it really is."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if covers(a, pb[:, 0], pb[:, 1]).any() or covers(b, pa[:, 0], pa[:, 1]).any():
        return 0.0
    edges_a = list(zip(pa, np.roll(pa, -1, axis=0), strict=True))
    edges_b = list(zip(pb, np.roll(pb, -1, axis=0), strict=True))
    if any(_segments_meet(p1, p2, q1, q2) for p1, p2 in edges_a for q1, q2 in edges_b):
        return 0.0
    return min(min(_to_segment(p, q1, q2) for p in pa for q1, q2 in edges_b),
               min(_to_segment(q, p1, p2) for q in pb for p1, p2 in edges_a))


def _to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-18), 0.0, 1.0))
    return float(np.hypot(*(p - (a + t * ab))))
