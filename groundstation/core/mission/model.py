"""The mission file: waypoints and survey items, geofence, recovery point and what to do after
(what `fly`, the API's import and export, and the store use), its validation, and the route it
flies: the waypoints with each survey expanded into terrain-following ones where it comes.

Validation is pydantic's (FastAPI's own): an error names the field by its path, e.g.
`waypoints.2.z`, so a 422 tells the pilot exactly what to fix.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from groundstation.core.flight.nominal import NominalModel
from groundstation.core.mission.survey import MAP_CELLS_MAX, Survey, expand, map_cells
from protocols.telemetry import TOF_MAX_M, TOF_MIN_M

MAX_SPEED_MPS = round(NominalModel().max_speed_mps, 2)
RETURN_SPEED_MPS = 0.4  # flying back to the recovery point
SPEED_MPS = 0.4  # a waypoint's speed where the mission file gives none


class _Strict(BaseModel):
    # Unknown keys are refused (a misspelt "headng_deg" must not silently mean "free heading").
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


Vec3 = tuple[float, float, float]


class Geofence(_Strict):
    """The room box the vehicle must stay in (m, room frame)."""

    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> Geofence:
        for axis, lo, hi in zip("xyz", self.min, self.max, strict=True):
            if not lo < hi:
                raise ValueError(f"geofence min.{axis} ({lo}) must be below max.{axis} ({hi})")
        return self

    def contains(self, p: Vec3, margin: float = 0.0) -> bool:
        return all(lo - margin <= v <= hi + margin for v, lo, hi in zip(p, self.min, self.max, strict=True))

    def contains_each(self, pos: np.ndarray) -> np.ndarray:
        """`contains` for each row of an (N, 3) array of positions (the lockstep campaigns)."""
        (x0, y0, z0), (x1, y1, z1) = self.min, self.max  # per axis: np.all over rows of three is slow
        x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1) & (z >= z0) & (z <= z1)

    def breach(self, p: Vec3) -> str | None:
        """Which face a flying vehicle at p is beyond, or None. Below the floor face is not a
        breach (the floor is there; a height estimate a centimetre under it is noise)."""
        for axis, v, lo, hi in zip("xyz", p, self.min, self.max, strict=True):
            if v > hi:
                return f"{axis} = {v:.2f} m beyond max {hi}"
            if v < lo and axis != "z":
                return f"{axis} = {v:.2f} m beyond min {lo}"
        return None


class Waypoint(_Strict):
    x: float
    y: float
    z: float = Field(
        ge=TOF_MIN_M, le=TOF_MAX_M, description="height above the take-off floor (m), within the ToF's range"
    )
    heading_deg: float | None = Field(default=None, description="heading to hold; null flies free heading (cheaper)")
    hold_s: float = Field(default=0.0, ge=0.0, le=3600.0)
    speed_mps: float = Field(default=SPEED_MPS, gt=0.0, le=MAX_SPEED_MPS)
    duty_cap_pct: float = Field(default=100.0, gt=0.0, le=100.0)
    follow_terrain: bool = Field(default=False, description="hold z as separation above whatever is below")


class PartOf(_Strict):
    """A vehicle's part of a fleet survey (core/mission/fleet_survey.py): whose, which, and the
    stored mission of the whole, whose map the parts' frames build together."""

    mission_id: str = Field(description="the fleet survey's mission: the whole polygon")
    vehicle: str
    part: int = Field(ge=1)
    of: int = Field(ge=1)


class Mission(_Strict):
    name: str = Field(default="", max_length=120)
    geofence: Geofence
    recovery: Vec3 = Field(description="where to return and land (m); z is the approach height")
    # (At least one waypoint even where surveys are flown: scripts rely on `waypoints[0]`, and the
    # API's schema only ever grows.)
    waypoints: list[Waypoint] = Field(min_length=1, max_length=500)
    surveys: list[Survey] = Field(default_factory=list, max_length=20,
                                  description="survey items, each flown after `after_waypoint` of the waypoints")
    acceptance_radius_m: float = Field(default=0.2, ge=0.05, le=2.0)
    on_complete: Literal["land", "return", "hold"] = "land"
    fault_recovery: Literal["spin", "blimp"] = Field(
        default="spin",
        description="after a rotor fault: spin while steering on the three motors left (lands nearer), "
        "or hold a heading as the paper's blimp",
    )
    part_of: PartOf | None = Field(default=None, description="a fleet survey's part: the whole it belongs to")

    @field_validator("recovery")
    @classmethod
    def _recovery_height(cls, v: Vec3) -> Vec3:
        if not TOF_MIN_M <= v[2] <= TOF_MAX_M:
            raise ValueError(f"recovery z must be within {TOF_MIN_M}..{TOF_MAX_M} m, got {v[2]}")
        return v

    @model_validator(mode="after")
    def _inside_fence(self) -> Mission:
        if not self.geofence.contains(self.recovery):
            raise ValueError(f"recovery {list(self.recovery)} lies outside the geofence")
        for i, w in enumerate(self.waypoints):
            if not self.geofence.contains((w.x, w.y, w.z)):
                raise ValueError(f"waypoints.{i} ({w.x}, {w.y}, {w.z}) lies outside the geofence")
        (x0, y0, _), (x1, y1, z1) = self.geofence.min, self.geofence.max
        for i, s in enumerate(self.surveys):
            if s.after_waypoint > len(self.waypoints):
                raise ValueError(f"surveys.{i}.after_waypoint ({s.after_waypoint}) is beyond the mission's "
                                 f"{len(self.waypoints)} waypoints")
            for k, (x, y) in enumerate(s.polygon):
                if not (x0 <= x <= x1 and y0 <= y <= y1):
                    raise ValueError(f"surveys.{i}.polygon.{k} ({x}, {y}) lies outside the geofence")
            if s.separation_m > z1:
                raise ValueError(f"surveys.{i}.separation_m ({s.separation_m}) is above the geofence's top ({z1})")
        if self.surveys and (cells := map_cells(self.surveys)) > MAP_CELLS_MAX:
            raise ValueError(f"surveys: their map would be {cells} cells of {self.surveys[0].cell_m} m, more than "
                             f"{MAP_CELLS_MAX}: a coarser cell_m or a smaller polygon")
        return self

    def route(self) -> list[Waypoint]:
        """The waypoints as flown: each survey expanded into its legs where it comes, held at its
        separation above what is below, its heading along the transects (the camera's rows)."""
        flown: list[Waypoint] = []
        for k in range(len(self.waypoints) + 1):
            for s in (s for s in self.surveys if s.after_waypoint == k):
                plan = expand(s)
                heading = round(math.degrees(plan.heading_rad), 2)
                flown += [Waypoint(x=x, y=y, z=s.separation_m, heading_deg=heading, speed_mps=s.speed_mps,
                                   follow_terrain=True) for leg in plan.legs for x, y in leg]
            if k < len(self.waypoints):
                flown.append(self.waypoints[k])
        return flown

    def frames(self) -> int:
        """The thermal frames the surveys are planned to take (the camera takes more: it runs at its rate)."""
        return sum(len(expand(s).frames) for s in self.surveys)

    def path_length_m(self, start: Vec3 = (0.0, 0.0, 0.0)) -> float:
        pts = [start] + [(w.x, w.y, w.z) for w in self.route()]
        return sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))


class MissionError(ValueError):
    """A mission file or id that cannot be used; the message says why."""


def parse_mission(text: str | bytes) -> Mission:
    """A mission from JSON text; MissionError naming the field on anything invalid."""
    try:
        return Mission.model_validate_json(text)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "mission"
        raise MissionError(f"{where}: {first['msg']} ({exc.error_count()} error(s))") from None
