"""The pilot's commands, each declared once: its name (the session's handler, `Commands.<name>`,
and the state table's key in `allowed_commands`), its REST path, its argument model, the states it
may run in, its name in a refusal, its button and confirmation in the Commands pane, and its help.

Everything else is made from this table or checked against it by one test
(tests/unit/protocols/test_commands.py): the REST routes, the browser's client, the flight
process's proxy, a replay's refusals, the state table and the Commands pane. Adding a command is
a row here and its handler in `session/commands.py`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from protocols.states import SessionState

S = SessionState


class TakeoffIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    height_m: float = Field(ge=0.1, le=4.0)


class TrackIn(BaseModel):
    """Whom to track: the largest person in view, or (`at`) the one under the pixel (u_px, v_px) of
    the front camera's frame; how long a lost target is waited for before holding; how far to
    keep from the person."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    target: Literal["largest", "at"] = "largest"
    u_px: float = Field(default=0.0, ge=0.0, le=1024.0)
    v_px: float = Field(default=0.0, ge=0.0, le=1024.0)
    lost_after_s: float = Field(default=3.0, gt=0.0, le=60.0)
    distance_m: float = Field(default=2.5, ge=1.0, le=6.0)


class StartIn(BaseModel):
    """A stored mission by its id (the API hands the session the mission itself)."""

    model_config = ConfigDict(extra="forbid")
    mission_id: str = Field(pattern=r"^[0-9a-f]{12}$")
    override_energy: bool = False


@dataclass(frozen=True)
class CommandSpec:
    """One command. `name` is the handler's and the state table's; `path` is REST's (POST
    /api/v1/commands/<path>, its operation named after the path); `noun` is how a refusal names it;
    `button` its label in the Commands pane (None: elsewhere on the page, or REST only); `confirm`
    what the pane's slider says it does (None: no confirmation); `body` the arguments' model, whose
    fields are the handler's keyword arguments."""

    name: str
    path: str
    noun: str
    states: frozenset[SessionState]
    help: str
    button: str | None = None
    confirm: str | None = None
    hint: str | None = None  # the button's tooltip, where it needs one
    body: type[BaseModel] | None = None

    @property
    def route_name(self) -> str:
        return self.path.replace("/", "_")


_ON_THE_FLOOR = frozenset({S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED})
_ANY_CONNECTED = frozenset(set(S) - {S.DISCONNECTED, S.CONNECTING, S.EMERGENCY_STOPPED})

ARM = CommandSpec(
    "arm", "arm", "arm", _ON_THE_FLOOR, button="Arm", confirm="arm", hint="after the pre-flight checklist",
    help="Arm, once every required item of the pre-flight checklist (`mission_id`: also the mission's) is "
         "green; refused naming the first red one.")
DISARM = CommandSpec(
    "disarm", "disarm", "disarm", _ON_THE_FLOOR | {S.ARMED}, button="Disarm", confirm="disarm",
    hint="on the ground only; in the air, the EMERGENCY STOP cuts the motors",
    help="Motors disabled, on the ground.")
CLEAR_FAULTS = CommandSpec(
    "clear_faults", "clear_faults", "clearing faults", _ON_THE_FLOOR,
    help="On the ground, after checking the failed motor: forget the fault.")
TAKEOFF = CommandSpec(
    "takeoff", "takeoff", "take-off", frozenset({S.ARMED}), button="Take off", confirm="take off", body=TakeoffIn,
    help="Take off to height_m above the floor and hold there.")
START_MISSION = CommandSpec(
    "start_mission", "start", "starting a mission", frozenset({S.ARMED, S.HOLDING}), button="Start mission",
    confirm="start the mission", body=StartIn,
    help="Start a stored mission (from the floor, armed, or from a hold); refused when the pre-flight energy "
         "check fails unless override_energy.")
PAUSE = CommandSpec(
    "pause", "pause", "pause", frozenset({S.MISSION}), button="Pause", help="Hold where it is; resume continues.")
RESUME = CommandSpec(
    "resume", "resume", "resume", frozenset({S.HOLDING}), button="Resume", help="Continue a paused mission.")
SKIP = CommandSpec(
    "skip", "skip", "skip", frozenset({S.MISSION, S.HOLDING}), button="Skip", help="On to the next waypoint.")
TRACK = CommandSpec(
    "track", "track", "tracking", frozenset({S.HOLDING, S.MISSION, S.TRACKING}), body=TrackIn,
    help="Follow a person the front camera sees (from a hold or a mission, which it pauses): the heading and "
         "height keep them centred, the distance is held from their size; a target unseen for lost_after_s "
         "makes the vehicle hold. The geofence, battery and fault failsafes apply.")
TRACK_STOP = CommandSpec(
    "track_stop", "track/stop", "stopping tracking", frozenset({S.TRACKING}),
    help="Let the person go and hold where it is.")
RETURN_HOME = CommandSpec(
    "return_home", "return", "return", frozenset({S.HOLDING, S.MISSION, S.TRACKING, S.LANDING}), button="Return",
    hint="fly to the mission's recovery point and land", help="Fly to the recovery point and land.")
LAND = CommandSpec(
    "land", "land", "land", frozenset({S.HOLDING, S.MISSION, S.TRACKING, S.RETURNING}), button="Land",
    confirm="land", help="Descend where it is and disarm on touchdown.")
EMERGENCY_STOP = CommandSpec(
    "emergency_stop", "emergency_stop", "emergency stop", _ANY_CONNECTED,
    help="Motors off and disarmed at once: BEAVIS floats.")

# In this order in `allowed_commands` and as the Commands pane's buttons.
COMMANDS: dict[str, CommandSpec] = {c.name: c for c in (
    ARM, DISARM, CLEAR_FAULTS, TAKEOFF, START_MISSION, PAUSE, RESUME, SKIP, TRACK, TRACK_STOP, RETURN_HOME, LAND,
    EMERGENCY_STOP)}
