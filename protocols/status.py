"""What the flight session reports when asked (`GET /api/v1/vehicle`, `fly`'s summary): typed
snapshots that cross from the flight process to the API process.

They are read-outs, not bus traffic; the API's response models are generated from them, so a
field added here appears in the API and its schema without a second definition.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from protocols.messages import Battery
from protocols.states import MissionState, SessionState


@dataclass(frozen=True)
class LinkState:
    connected: bool
    uri: str


@dataclass(frozen=True)
class Reached:
    waypoint: int  # 1-based
    error_m: float  # distance from the waypoint on first arrival (estimate)


@dataclass(frozen=True)
class MissionProgress:
    mission_id: str | None
    leg: int  # 0-based index of the waypoint flown to; == of_legs when done
    of_legs: int
    phase: MissionState
    reached: tuple[Reached, ...]
    skipped: tuple[int, ...]  # 1-based waypoints skipped


@dataclass(frozen=True)
class FaultRecord:
    """A rotor fault detected in flight."""

    motor: int  # 1..4
    t_s: float | None  # vehicle time of the detection
    confidence: float
    detector: str
    cleared: bool = False  # the pilot checked the motor on the ground (clear_faults)


@dataclass(frozen=True)
class Box:
    min: tuple[float, ...]
    max: tuple[float, ...]


@dataclass(frozen=True)
class TerrainBox:
    """Something on the floor that the station knows of (on the emulated vehicle: what was
    injected), drawn in the 3D view: its extent from the floor up, and its top's temperature."""

    min: tuple[float, ...]
    max: tuple[float, ...]
    temp_c: float | None  # None: the room's
    remaining_s: float  # until it is taken away


@dataclass(frozen=True)
class RoofOutline:
    """A roof of the world the station was given (`--world`), as a map of the block shows it: its
    outline on the floor and its height. Never its leaks: those are for the camera to find."""

    name: str
    corners: tuple[tuple[float, float], ...]
    height_m: float


@dataclass(frozen=True)
class FlightSummary:
    """The current (or last) flight, from take-off to touchdown."""

    flight_time_s: float | None
    energy_mAh: float
    predicted_energy_mAh: float | None
    predicted_flight_time_s: float | None


@dataclass(frozen=True)
class VehicleSnapshot:
    state: SessionState
    link: LinkState
    emulated: bool
    position_m: tuple[float, ...]
    yaw_deg: float
    separation_m: float
    battery: Battery
    mission: MissionProgress | None
    faults: tuple[FaultRecord, ...]
    geofence: Box
    recovery: tuple[float, ...]
    calibrated: bool
    flight: FlightSummary
    terrain: tuple[TerrainBox, ...] = ()
    roofs: tuple[RoofOutline, ...] = ()  # the world's, where the station was given one
    replay: bool = False  # a recorded flight played back (`beavis-gs replay`): no vehicle, no commands
    allowed_commands: tuple[str, ...] = ()  # the commands the session would carry out now (its state table)
    camera_uri: str | None = None  # the front camera's stream (tcp://HOST:PORT), where there is one


@dataclass(frozen=True)
class ParamInfo:
    """One vehicle parameter as its TOC and last read give it."""

    name: str
    value: float | None
    type: str  # C type name, as cflib gives it
    writable: bool


@dataclass(frozen=True)
class LoopStats:
    """The 100 Hz loop's health over a window: telemetry-to-command latency, late ticks (answered
    after the next sample was due), gaps (vehicle samples that never arrived)."""

    window_s: float = 0.0
    ticks: int = 0
    late_ticks: int = 0
    late: tuple[tuple[float, float], ...] = ()  # (sent at, monotonic s; latency, ms) of the last late ticks
    telemetry_gaps: int = 0
    send_errors: int = 0
    ticks_total: int = 0
    latency_ms: dict[str, float | None] = field(default_factory=dict)  # p50, p99, max
    priority: str = "normal"  # what the OS granted the flight process
    bridge_dropped: int = 0  # bus messages the bridge to the API process had to drop (its reader stalled)


@dataclass(frozen=True)
class PreflightItem:
    """One item of the pre-flight checklist: green or red, and why. A red `required` item refuses
    arming; a red advisory one (the thermal camera) is only said."""

    name: str  # link, calibrated, battery, motors, geofence, energy, recorder, disk, thermal_camera
    ok: bool
    detail: str
    required: bool = True


@dataclass(frozen=True)
class Preflight:
    """The checklist before arming; `ready` when no required item is red."""

    ready: bool
    items: tuple[PreflightItem, ...]


@dataclass(frozen=True)
class ReplayState:
    """Where the replay is: what `/api/v1/replay` answers and the Replay pane shows."""

    file: str
    duration_s: float
    position_s: float
    speed: float
    playing: bool
    start_unix_s: float  # the recording's first message, wall clock
    mission_json: str = ""  # the mission the flight flew, from the log ("" if none)
