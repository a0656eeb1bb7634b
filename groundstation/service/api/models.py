"""The API's request and response models.

Responses that carry the station's own types are generated from them (protocols' messages and
status snapshots, the energy estimate), so a field added there appears here and in
/openapi.json without a second definition. Response models that allow additional properties
tell clients so: responses gain fields, they never lose or rename one.
"""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.mission.model import Mission
from protocols import messages, status
from protocols.control_lines import SimTruth
from protocols.states import JobState


class Out(BaseModel):
    """A response that may gain fields."""

    model_config = ConfigDict(extra="allow")


_MODELS: dict[type, type[BaseModel]] = {}  # dataclass -> its generated model, for nested fields


def _translate(tp: Any) -> Any:
    """A dataclass field's type with every dataclass in it replaced by its generated model, and
    every string enum by the Literal of its values (in /openapi.json a string with its `enum`, as
    the field was a string before it was typed: the schema only grows)."""
    if tp in _MODELS:
        return _MODELS[tp]
    if isinstance(tp, type) and issubclass(tp, enum.StrEnum):
        return Literal[tuple(m.value for m in tp)]
    args = typing.get_args(tp)
    if not args:
        return tp
    origin = typing.get_origin(tp)
    new = tuple(_translate(a) for a in args)
    if origin in (types.UnionType, typing.Union):
        out = new[0]
        for a in new[1:]:
            out = out | a
        return out
    return origin[new] if origin is not None else tp


def model_of(cls: type, name: str, *, base: type[BaseModel] = BaseModel, optional: typing.Iterable[str] = (),
             **extra: Any) -> type[BaseModel]:
    """A pydantic model named `name` with the fields of dataclass `cls` (its defaults kept), the
    `optional` ones nullable and defaulting to None, plus `extra` fields as (type, default)."""
    hints = typing.get_type_hints(cls)
    optional = set(optional)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        tp = _translate(hints[f.name])
        if f.name in optional:
            fields[f.name] = (tp | None, None)
        elif f.default is not dataclasses.MISSING:
            fields[f.name] = (tp, f.default)
        elif f.default_factory is not dataclasses.MISSING:
            fields[f.name] = (tp, f.default_factory())  # (pydantic copies a mutable default for each instance)
        else:
            fields[f.name] = (tp, ...)
    doc = (
        cls.__doc__ if cls.__doc__ and not cls.__doc__.startswith(cls.__name__ + "(") else None
    )  # (not dataclass's own)
    model = create_model(name, __base__=base, __doc__=doc, **fields, **extra)
    _MODELS[cls] = model
    return model


# --- generated from the station's types (nested ones first) -----------------------------------
BatteryOut = model_of(messages.Battery, "BatteryOut", base=Out)
LinkOut = model_of(status.LinkState, "LinkOut", base=Out)
ReachedOut = model_of(status.Reached, "ReachedOut")
MissionProgressOut = model_of(status.MissionProgress, "MissionProgressOut", base=Out)
FaultOut = model_of(status.FaultRecord, "FaultOut", base=Out)
FenceOut = model_of(status.Box, "FenceOut")
TerrainBoxOut = model_of(status.TerrainBox, "TerrainBoxOut", base=Out)
FlightOut = model_of(status.FlightSummary, "FlightOut", base=Out)
VehicleOut = model_of(status.VehicleSnapshot, "VehicleOut", base=Out, pilot=(str | None, None))
ReplayOut = model_of(status.ReplayState, "ReplayOut", base=Out)
PreflightItemOut = model_of(status.PreflightItem, "PreflightItemOut", base=Out)
PreflightOut = model_of(status.Preflight, "PreflightOut", base=Out)


class ReplayIn(BaseModel):
    """A change to a replay: any of play or pause, a jump, a speed."""

    model_config = ConfigDict(extra="forbid")
    playing: bool | None = None
    position_s: float | None = Field(None, ge=0.0, description="seconds from the recording's start")
    speed: float | None = Field(None, ge=0.1, le=10.0)
# Before the first health report only `connected` and `uri` are known.
LinkHealthOut = model_of(
    messages.LinkHealth,
    "LinkHealthOut",
    base=Out,
    optional=[f.name for f in dataclasses.fields(messages.LinkHealth) if f.name not in ("connected", "uri")],
)
SessionEventOut = model_of(messages.SessionEvent, "SessionEventOut", base=Out,
                           unix_s=(float | None, None))  # (wall clock; t_ns is the station's monotonic clock)
LoopStatsOut = model_of(status.LoopStats, "LoopStatsOut", base=Out)
EnergyOut = model_of(EnergyEstimate, "EnergyOut")
ParamOut = model_of(status.ParamInfo, "ParamOut")
TruthOut = model_of(SimTruth, "TruthOut")
# (Generated classes are values to a type checker, not types: their lists are spelt once, here.)
SessionEventList = list[SessionEventOut]  # type: ignore[valid-type]
ParamList = list[ParamOut]  # type: ignore[valid-type]


# --- the API's own ------------------------------------------------------------------------------
class CommandOut(BaseModel):
    ok: bool
    state: str
    detail: str = ""


class StartOut(CommandOut):
    energy: EnergyOut  # type: ignore[valid-type]


class Problem(BaseModel):
    detail: str


class GroupIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    vehicles: list[str] | None = Field(None, description="the targets' ids; null or no body: every vehicle")


class GroupResultOut(Out):
    vehicle: str
    ok: bool
    status: int = Field(description="what the vehicle's own route would have answered")
    state: str | None = Field(description="its state once carried out")
    detail: str


class GroupOut(Out):
    ok: bool = Field(description="every target carried it out")
    detail: str = Field(description="who refused, and why (empty when none did)")
    results: list[GroupResultOut]


class FleetSurveyIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    mission_id: str = Field(description="a stored mission with one survey item: the polygon split between the vehicles")
    vehicles: list[str] | None = Field(None, description="the vehicles flying it, armed or holding; null: every one")
    override_energy: bool = Field(False, description="start a part whose pre-flight energy check fails")


class FleetPartOut(Out):
    vehicle: str
    mission_id: str = Field(description="the part's own stored mission, flown by that vehicle")
    part: int = Field(description="1.. across the transects, from the survey's low side")
    polygon: list[tuple[float, float]] = Field(description="the part's strip of the polygon (m)")
    survey_time_s: float = Field(description="its legs' flying time, as the energy estimate times them")
    started: bool
    status: int = Field(description="what the vehicle's own start route would have answered")
    detail: str = Field(description="why it was left unflown (empty when it started)")


class FleetSurveyOut(Out):
    ok: bool = Field(description="every part started")
    detail: str = Field(description="the parts left unflown, and why (empty when none)")
    mission_id: str = Field(description="the whole survey's mission: the merged map's mission_id on every "
                            "flying vehicle's /survey/grid and /survey/status")
    parts: list[FleetPartOut]


class FleetRadioOut(Out):
    """The radio a vehicle shares with others (`serve --shared-radio`)."""

    vehicles: list[str] = Field(description="every vehicle on it")
    thermal_every: int = Field(description="each one's thermal camera sends one whole frame in this many")
    planned_share: float = Field(description="of its 250 kbps, what they are planned to take together (core/radio.py)")
    share: float | None = Field(description="of its 250 kbps, what they took together over the last second")


class FleetVehicleOut(Out):
    """One of the station's vehicles: who it is, where its routes are, and how it stands."""

    id: str = Field(description="stable across restarts: b1, b2, ... in the fleet's order")
    colour: str = Field(description="its colour on every page, #rrggbb")
    home_m: tuple[float, float] = Field(description="where it was set down, in the world's frame (m)")
    path: str = Field(description="its routes: /api/v1/vehicles/{id}/... (the first's also at /api/v1/...)")
    pilot: str | None = Field(description="who holds its lease")
    status: VehicleOut | None = Field(  # type: ignore[valid-type]
        description="its /vehicle; null while its flight process does not answer")
    radio: FleetRadioOut | None = Field(None, description="the radio it shares with others; null: one of its own")
    pilot_lost: str = Field("hold", description="what it does in the air when its pilot's page goes: hold, continue, "
                            "return or land (serve --pilot-lost [ID=]ACTION)")


class MissionRecord(BaseModel):
    id: str
    mission: Mission


class MissionListItem(BaseModel):
    id: str
    name: str
    waypoints: int
    valid: bool
    error: str = ""


class ParamIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    value: float


class MotorFaultIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    motor: int = Field(ge=1, le=4, description="1..4")
    health: float = Field(default=0.0, ge=0.0, le=1.0, description="share of its thrust the motor keeps (0 = stopped)")


class GustIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    vx_mps: float = Field(ge=-5.0, le=5.0)
    vy_mps: float = Field(ge=-5.0, le=5.0)
    duration_s: float = Field(default=3.0, ge=0.2, le=60.0)


class PersonIn(BaseModel):
    """A person in the emulated front camera's world: added (or moved, if the id is there) at (x, y),
    walking straight along heading_deg at speed_mps for length_m, then standing; speed 0 stands."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    person_id: int = Field(default=1, ge=0, le=255)
    x: float = Field(ge=-100.0, le=100.0)
    y: float = Field(ge=-100.0, le=100.0)
    heading_deg: float = Field(default=0.0, ge=-360.0, le=360.0)
    speed_mps: float = Field(default=0.0, ge=0.0, le=3.0)
    length_m: float = Field(default=20.0, ge=0.0, le=1000.0)


class ObstacleIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    x_min: float = Field(ge=-50, le=50)
    x_max: float = Field(ge=-50, le=50)
    y_min: float = Field(ge=-50, le=50)
    y_max: float = Field(ge=-50, le=50)
    top_m: float = Field(ge=0.0, le=3.0)
    duration_s: float = Field(default=10.0, ge=0.1, le=3600.0)
    temp_c: float | None = Field(default=None, ge=-40.0, le=300.0,
                                 description="its top's temperature, as the thermal camera sees it (null: the room's)")


class LinkCutIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    duration_s: float = Field(ge=0.05, le=10.0)


class JobOut(Out):
    """Log work taking longer than a moment (api/jobs.py)."""

    job_id: str
    what: str
    state: JobState
    progress: float  # 0..1 of the log read
    started_unix_s: float
    status_url: str
    result_url: str  # the answer the request would have given, once done


class LogOut(BaseModel):
    name: str
    size_bytes: int
    modified_unix_s: float
    finished: bool = True  # False: a station stopped without finishing it (POST .../recover)
    flight: bool = False  # a flight's log (its report and survey apply), not a session's ground file


class LeaseIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    pilot: str = Field(min_length=1, max_length=64, pattern=r"^[\w .@-]+$")
    takeover: bool = Field(default=False, description="take the lease from its current holder (they are told)")


class LeaseOut(BaseModel):
    held: bool
    pilot: str | None = None
    since_unix_s: float | None = None


class LeaseGrant(LeaseOut):
    lease_id: str


class TopicOut(BaseModel):
    topic: str
    schema_: dict[str, Any] = Field(alias="schema")
