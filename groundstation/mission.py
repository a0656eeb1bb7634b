"""Missions: the waypoint file format (what `fly`, import and export use), its validation, and the
on-disk store behind the REST CRUD.

Validation is pydantic's (FastAPI's own): an error names the field by its path, e.g.
`waypoints.2.z`, so a 422 tells the pilot exactly what to fix.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import uuid
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from groundstation.flight.nominal import NominalModel

TOF_MIN_M = 0.1  # the VL53L1x's usable range, which altitude hold relies on
TOF_MAX_M = 4.0
MAX_SPEED_MPS = round(NominalModel().max_speed_mps, 2)
RETURN_SPEED_MPS = 0.4  # flying back to the recovery point
_ID = re.compile(r"^[0-9a-f]{12}$")


class _Strict(BaseModel):
    # Unknown keys are refused (a misspelt "headng_deg" must not silently mean "free heading").
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


Vec3 = tuple[float, float, float]


class Geofence(_Strict):
    """The room box the vehicle must stay in (m, room frame)."""

    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> "Geofence":
        for axis, lo, hi in zip("xyz", self.min, self.max):
            if not lo < hi:
                raise ValueError(f"geofence min.{axis} ({lo}) must be below max.{axis} ({hi})")
        return self

    def contains(self, p: Vec3, margin: float = 0.0) -> bool:
        return all(lo - margin <= v <= hi + margin for v, lo, hi in zip(p, self.min, self.max))

    def breach(self, p: Vec3) -> str | None:
        """Which face a flying vehicle at p is beyond, or None. Below the floor face is not a
        breach (the floor is there; a height estimate a centimetre under it is noise)."""
        for axis, v, lo, hi in zip("xyz", p, self.min, self.max):
            if v > hi:
                return f"{axis} = {v:.2f} m beyond max {hi}"
            if v < lo and axis != "z":
                return f"{axis} = {v:.2f} m beyond min {lo}"
        return None


class Waypoint(_Strict):
    x: float
    y: float
    z: float = Field(ge=TOF_MIN_M, le=TOF_MAX_M, description="height above the take-off floor (m), within the ToF's range")
    heading_deg: float | None = Field(default=None, description="heading to hold; null flies free heading (cheaper)")
    hold_s: float = Field(default=0.0, ge=0.0, le=3600.0)
    speed_mps: float = Field(default=0.4, gt=0.0, le=MAX_SPEED_MPS)
    duty_cap_pct: float = Field(default=100.0, gt=0.0, le=100.0)
    follow_terrain: bool = Field(default=False, description="hold z as separation above whatever is below")


class Mission(_Strict):
    name: str = Field(default="", max_length=120)
    geofence: Geofence
    recovery: Vec3 = Field(description="where to return and land (m); z is the approach height")
    waypoints: list[Waypoint] = Field(min_length=1, max_length=500)
    acceptance_radius_m: float = Field(default=0.2, ge=0.05, le=2.0)
    on_complete: Literal["land", "return", "hold"] = "land"
    fault_recovery: Literal["spin", "blimp"] = Field(
        default="spin",
        description="after a rotor fault: spin while steering on the three motors left (lands nearer), or hold a heading as the paper's blimp",
    )

    @field_validator("recovery")
    @classmethod
    def _recovery_height(cls, v: Vec3) -> Vec3:
        if not TOF_MIN_M <= v[2] <= TOF_MAX_M:
            raise ValueError(f"recovery z must be within {TOF_MIN_M}..{TOF_MAX_M} m, got {v[2]}")
        return v

    @model_validator(mode="after")
    def _inside_fence(self) -> "Mission":
        if not self.geofence.contains(self.recovery):
            raise ValueError(f"recovery {list(self.recovery)} lies outside the geofence")
        for i, w in enumerate(self.waypoints):
            if not self.geofence.contains((w.x, w.y, w.z)):
                raise ValueError(f"waypoints.{i} ({w.x}, {w.y}, {w.z}) lies outside the geofence")
        return self

    def path_length_m(self, start: Vec3 = (0.0, 0.0, 0.0)) -> float:
        pts = [start] + [(w.x, w.y, w.z) for w in self.waypoints]
        return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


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


class MissionStore:
    """Missions kept as JSON files in one directory, one per id, each exactly the mission file.

    Writes go to a temporary file and are renamed into place, so a crash never leaves half a
    mission; ids are never reused, so an import never overwrites anything."""

    def __init__(self, directory: str | os.PathLike) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)

    def _path(self, mission_id: str) -> Path:
        if not _ID.match(mission_id):
            raise KeyError(mission_id)
        return self.dir / f"{mission_id}.json"

    def list(self) -> list[tuple[str, Mission | None, str]]:
        """(id, mission or None if the file no longer validates, error) for every stored file."""
        out = []
        for path in sorted(self.dir.glob("*.json")):
            if not _ID.match(path.stem):
                continue
            try:
                out.append((path.stem, parse_mission(path.read_bytes()), ""))
            except (MissionError, OSError) as exc:
                out.append((path.stem, None, str(exc)))
        return out

    def get(self, mission_id: str) -> Mission:
        path = self._path(mission_id)
        if not path.exists():
            raise KeyError(mission_id)
        return parse_mission(path.read_bytes())

    def create(self, mission: Mission) -> str:
        mission_id = uuid.uuid4().hex[:12]
        self._write(mission_id, mission)
        return mission_id

    def put(self, mission_id: str, mission: Mission) -> None:
        if not self._path(mission_id).exists():
            raise KeyError(mission_id)
        self._write(mission_id, mission)

    def delete(self, mission_id: str) -> None:
        path = self._path(mission_id)
        if not path.exists():
            raise KeyError(mission_id)
        path.unlink()

    def _write(self, mission_id: str, mission: Mission) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".tmp-", suffix=".json")
        with os.fdopen(fd, "w") as f:
            json.dump(mission.model_dump(mode="json"), f, indent=2)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self._path(mission_id))
