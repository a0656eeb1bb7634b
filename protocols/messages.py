"""Typed messages of the topic bus (docs/BUS.md). One module holds them all; each names its topic.

Times: `t_ns` is the ground station's monotonic clock at publication (the MCAP log time),
`t_vehicle_ms` the vehicle's log timestamp where it stamped one.
"""

from __future__ import annotations

import base64
import dataclasses
import enum
import functools
import math
import types
import typing
from collections.abc import Callable
from dataclasses import Field, dataclass
from typing import Any, ClassVar, Literal, Protocol

import msgspec

from protocols.errors import ProtocolError
from protocols.states import BatteryState, EventKind, MissionState, SessionState, Severity


class Message(Protocol):
    """What the bus carries: a frozen dataclass that names its topic and is stamped with the
    station's monotonic time. The bus is keyed by the class, so a subscriber's type is the
    message's."""

    TOPIC: ClassVar[str]
    __dataclass_fields__: ClassVar[dict[str, Field[Any]]]  # (a dataclass: `dataclasses.replace` takes it)

    @property
    def t_ns(self) -> int: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class Telemetry:
    """The 100 Hz log block: the raw sensors the flight core reads (one vehicle)."""

    TOPIC: ClassVar[str] = "/vehicle/telemetry"
    UNITS: ClassVar[dict[str, str]] = {"flow_dx": "px", "flow_dy": "px"}
    t_ns: int
    t_vehicle_ms: int
    gyro_z_dps: float
    acc_x_g: float
    acc_y_g: float
    acc_z_g: float
    zrange_mm: int
    flow_dx: int
    flow_dy: int
    flow_squal: int
    vbat_v: float  # from the slower block: its latest value
    last_seq: int  # the last MotorCommand the vehicle applied


@dataclass(frozen=True, slots=True, kw_only=True)
class MotorCommandSent:
    """What the control loop sent, and how long after the telemetry that caused it."""

    TOPIC: ClassVar[str] = "/flight/motor_command"
    UNITS: ClassVar[dict[str, str]] = {"pwm": "PWM/65535"}
    t_ns: int
    seq: int
    pwm: tuple[int, int, int, int]
    tick_latency_ns: int


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightState:
    """The estimator's state and the controller's mode (one vehicle)."""

    TOPIC: ClassVar[str] = "/flight/state"
    UNITS: ClassVar[dict[str, str]] = {"x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s",
                                       "yaw": "rad", "sep": "m", "wz": "rad/s", "terrain": "m"}
    t_ns: int
    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    yaw: float
    sep: float
    mode: int
    wz: float = 0.0
    terrain: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkEvent:
    TOPIC: ClassVar[str] = "/link/event"
    t_ns: int
    uri: str
    connected: bool
    reason: str


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkHealth:
    """Once a second: traffic both ways, loss and round trip, and the share of a 250 kbps radio.

    The radio share counts each packet's CRTP bytes plus an assumed 10 bytes of Crazyradio ESB
    framing (preamble, address, control field, CRC) and the acknowledgement that carries the
    downlink."""

    TOPIC: ClassVar[str] = "/link/health"
    UNITS: ClassVar[dict[str, str]] = {"radio_share": "fraction"}
    t_ns: int
    uri: str
    connected: bool
    up_pps: float
    down_pps: float
    up_bps: float
    down_bps: float
    loss_pct: float
    rtt_ms: float
    radio_share: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Setpoint:
    """What the controller was asked to do this tick (mode names: controller.Mode)."""

    TOPIC: ClassVar[str] = "/flight/setpoint"
    UNITS: ClassVar[dict[str, str]] = {"target": "m", "yaw": "rad", "duty_cap": "fraction"}
    t_ns: int
    mode: str
    target: tuple[float, float, float]
    yaw: float | None  # rad; None = free heading
    follow_terrain: bool
    speed_mps: float
    duty_cap: float


@dataclass(frozen=True, slots=True, kw_only=True)
class FaultStatus:
    """The fault monitor's verdict: 10 Hz, and at once on a detection."""

    TOPIC: ClassVar[str] = "/flight/fault"
    t_ns: int
    detector: str
    detected: bool
    motor: int | None  # 1..4
    t_detect_s: float | None  # vehicle time
    confidence: float
    mode: str  # "normal" or "fault-tolerant"


@dataclass(frozen=True, slots=True, kw_only=True)
class FaultResiduals:
    """Every fault detector's statistics against its alarm thresholds (10 Hz), the one acted on and
    those watching in shadow: what the Faults pane plots, and what a log keeps to tune them by."""

    TOPIC: ClassVar[str] = "/flight/fault_residuals"
    t_ns: int
    active: str  # the detector whose verdict flies the vehicle
    detectors: tuple[str, ...]  # which detector each statistic is of
    names: tuple[str, ...]  # the statistic, its unit named
    values: tuple[float, ...]
    thresholds: tuple[float, ...]  # an alarm needs value > threshold


@dataclass(frozen=True, slots=True, kw_only=True)
class Battery:
    """The battery as the station sees it: 10 Hz."""

    TOPIC: ClassVar[str] = "/vehicle/battery"
    t_ns: int
    vbat_v: float
    charge_pct: float
    current_a: float  # estimated from the motor commands (the vehicle measures no current)
    used_mAh: float
    remaining_s: float | None  # at the recent consumption and the active duty cap
    state: BatteryState


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleStatus:
    """The vehicle's own report on the app channel (it answers every arm, disarm, stop and fault
    injection): arming, its motor watchdog, which motors run, the last command applied."""

    TOPIC: ClassVar[str] = "/vehicle/status"
    t_ns: int
    armed: int  # 0 or 1, as on the wire
    watchdog_tripped: int
    motor_enable_mask: int  # bit i: motor i + 1 may run
    last_seq: int
    firmware_version: int  # major << 8 | minor


@dataclass(frozen=True, slots=True, kw_only=True)
class AppHealth:
    """The BEAVIS app's own report in the 10 Hz block, published when it changes: the app-channel
    packets it ignored as malformed, and its thermal camera's state (an error there: no frames)."""

    TOPIC: ClassVar[str] = "/vehicle/app"
    t_ns: int
    malformed: int
    thermal_state: int  # protocols.appchannel.ThermalState
    thermal: str  # its name, lower case ("ok", "i2c_error", ...)


@dataclass(frozen=True, slots=True, kw_only=True)
class ThermalFrame:
    """The downward thermal camera's newest whole frame (MLX90640: 32 x 24 pixels, deg C), as the
    vehicle sends it (4 Hz): reassembled from app-channel chunks and given out only whole and with
    its CRC right; a frame that lost a chunk or failed its CRC is counted in `dropped`, never shown."""

    TOPIC: ClassVar[str] = "/camera/thermal"
    UNITS: ClassVar[dict[str, str]] = {"celsius": "degC"}
    t_ns: int
    frame_id: int  # the vehicle's, u16 (wraps)
    width: int
    height: int
    celsius: tuple[float, ...]  # row-major: row 0 ahead of the vehicle, column 0 on its left
    min_c: float
    max_c: float
    dropped: int  # frames lost so far on this connection
    # When its first chunk came: the nearest the station knows of when it was taken (its 37 chunks
    # take about 0.19 s to cross), the time the map looks the pose up at. 0: not known.
    first_chunk_t_ns: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class DutyCycle:
    """Per motor (M1..M4): share of ticks the motor ran and its mean PWM, over 1 s and 10 s: 1 Hz."""

    TOPIC: ClassVar[str] = "/flight/duty_cycle"
    UNITS: ClassVar[dict[str, str]] = {"on_fraction_1s": "fraction", "on_fraction_10s": "fraction",
                                       "mean_pwm_1s": "PWM/65535", "mean_pwm_10s": "PWM/65535"}
    t_ns: int
    on_fraction_1s: tuple[float, float, float, float]
    on_fraction_10s: tuple[float, float, float, float]
    mean_pwm_1s: tuple[float, float, float, float]
    mean_pwm_10s: tuple[float, float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionStatus:
    """Where the executor is: 2 Hz and on every change."""

    TOPIC: ClassVar[str] = "/mission/status"
    UNITS: ClassVar[dict[str, str]] = {"reached": "m"}
    t_ns: int
    mission_id: str | None
    leg: int  # 0-based index of the waypoint flown to; == of_legs when done
    of_legs: int
    state: MissionState
    distance_m: float | None
    eta_s: float | None
    energy_ok: bool
    reached: tuple[float, ...]  # per reached waypoint, its error (m) on arrival
    predicted_energy_mAh: float | None = None  # the pre-flight check made when the mission started
    predicted_flight_time_s: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionEdit:
    """A stored mission created, imported, replaced or deleted (through the API, which the UI's
    editor uses too): the log keeps every version of a plan beside the flight that flew it."""

    TOPIC: ClassVar[str] = "/mission/edit"
    t_ns: int
    mission_id: str
    action: str  # "created", "imported", "replaced", "deleted"
    mission_json: str  # the mission as stored ("" once deleted)


@dataclass(frozen=True, slots=True, kw_only=True)
class SessionEvent:
    """A transition of the flight session, or a notable happening in it (from == to)."""

    TOPIC: ClassVar[str] = "/session/event"
    t_ns: int
    from_state: SessionState
    to_state: SessionState
    reason: str
    by: str  # pilot id, or "auto"
    kind: EventKind
    motor: int | None = None  # 1..4 for fault events
    severity: Severity = Severity.INFO  # an alarm is one the pilot must acknowledge: `severity_of`


ALARM_STATES = frozenset({SessionState.DISCONNECTED, SessionState.EMERGENCY_STOPPED, SessionState.FAULT_RECOVERY})
WARNING_KINDS = frozenset({EventKind.FAULT, EventKind.BATTERY, EventKind.GEOFENCE, EventKind.LINK, EventKind.RECORDER,
                           EventKind.TARGET, EventKind.SURVEY, EventKind.TRAFFIC})  # (target: lost)
ALARM_KINDS = frozenset({EventKind.GEOFENCE, EventKind.RECORDER, EventKind.STATION})


def severity_of(kind: EventKind, to_state: SessionState, reason: str) -> Severity:
    """A session event's severity, judged once where it is made: an alarm (the geofence, the
    recorder stopped, the station's own trouble, a critical battery, the link lost, an emergency
    stop, a rotor fault's recovery) stays on the pilot's screen until acknowledged; a warning is
    worth a look; the rest is information."""
    if kind in ALARM_KINDS or (kind == EventKind.BATTERY and "critical" in reason) or to_state in ALARM_STATES and (
            kind == EventKind.TRANSITION):
        return Severity.ALARM
    return Severity.WARNING if kind in WARNING_KINDS else Severity.INFO


@dataclass(frozen=True, slots=True, kw_only=True)
class LogLine:
    """A line of the station's own log (Python's logging: cflib's warnings, ours), so that a
    flight's file holds what the software said while it flew."""

    TOPIC: ClassVar[str] = "/station/log"
    t_ns: int
    level: str  # "DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"
    name: str  # the logger's, e.g. "cflib.crazyflie"
    message: str
    process: str  # "flight" or "api"


@dataclass(frozen=True, slots=True, kw_only=True)
class RecorderStatus:
    """The flight recorder's account of itself (1 Hz): what it writes to, what it wrote and what it
    had to drop (its queue full), and why it stopped, if it did (a full disk, say)."""

    TOPIC: ClassVar[str] = "/recorder/status"
    t_ns: int
    file: str  # the file now written ("" once stopped)
    files: tuple[str, ...]  # every file this run wrote, oldest first
    written: int
    dropped: int
    error: str | None  # set once recording stopped; the flight goes on


@dataclass(frozen=True, slots=True, kw_only=True)
class SurveyGrid:
    """One of the live survey's maps (the station's, from the frames and poses so far), once a
    second while it grows: `layer` "thermal" (C) or "height" (m above the take-off floor), row-major
    from (x0, y0) with rows along +y, NaN (JSON null) where nothing was seen."""

    TOPIC: ClassVar[str] = "/survey/grid"
    UNITS: ClassVar[dict[str, str]] = {"x0": "m", "y0": "m"}
    t_ns: int
    mission_id: str | None
    layer: str
    x0: float
    y0: float
    cell_m: float
    width: int
    height: int
    values: tuple[float, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class SurveyStatus:
    """The live survey, once a second: frames mapped, the share of the surveys' polygons imaged, and
    the roofs found so far in the height map, one entry each in the roof_ tuples."""

    TOPIC: ClassVar[str] = "/survey/status"
    t_ns: int
    mission_id: str | None
    frames: int
    coverage_pct: float
    surveyed_m2: float
    roof_x_m: tuple[float, ...]
    roof_y_m: tuple[float, ...]
    roof_area_m2: tuple[float, ...]
    roof_height_m: tuple[float, ...]
    roof_mean_c: tuple[float, ...]  # NaN (null) for a roof not imaged yet
    roof_max_c: tuple[float, ...]
    roof_warm_share_pct: tuple[float, ...]
    error: str = ""  # why the map stopped ("" while it maps): the figures above are the last it made
    unflown: tuple[str, ...] = ()  # a fleet survey's vehicles that left their part before its end (lost, home)


@dataclass(frozen=True, slots=True, kw_only=True)
class FrontFrame:
    """One whole frame of the AI-deck's front camera (HM01B0, greyscale), as the deck sent it:
    a JPEG file, or raw 8-bit pixels row by row. The station stamps it when its last byte came
    (the deck sends no time)."""

    TOPIC: ClassVar[str] = "/camera/front/frame"  # (the logs keep them as Foxglove's /camera/front images)
    # Not written to the logs as JSON, nor streamed to a client asking for every topic: its JPEG in
    # base64 at every frame would be a third bigger than the picture and most of the traffic.
    AS_JSON: ClassVar[bool] = False
    t_ns: int
    frame_id: int  # counted by the station from its connection to the deck
    width: int
    height: int
    format: Literal["jpeg", "raw"]
    data: bytes


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraStats:
    """The front camera's stream, once a second: whether it is connected, its frame rate, and what
    was dropped (frames, by reason) or lost (connections)."""

    TOPIC: ClassVar[str] = "/camera/front/stats"
    UNITS: ClassVar[dict[str, str]] = {"fps": "Hz", "rate_bps": "bit/s"}
    t_ns: int
    uri: str
    connected: bool
    frames: int
    fps: float
    rate_bps: float
    dropped: int  # frames (and stray packets) dropped in all
    bad_magic: int
    truncated: int
    oversized: int
    undecodable: int  # whole frames whose JPEG or pixels did not decode
    other: int  # packets where a header had to be, of another function, or a header refused otherwise
    connections_lost: int  # a stream that broke (its framing lost, silence, closed), reconnected by itself
    last_error: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Detections:
    """What the person detector found in one front-camera frame, and the people the tracker
    follows after it: boxes in the frame's pixels (x0, y0 top left, x1, y1 bottom right), one
    entry each in the det_ tuples and the track_ tuples."""

    TOPIC: ClassVar[str] = "/tracking/detections"  # (the logs also draw them: /camera/front/detections)
    UNITS: ClassVar[dict[str, str]] = {"det_x0": "px", "det_y0": "px", "det_x1": "px", "det_y1": "px",
                                       "track_x0": "px", "track_y0": "px", "track_x1": "px", "track_y1": "px"}
    t_ns: int
    frame_id: int
    frame_t_ns: int  # the frame's own stamp (when it came), what latencies are counted from
    width: int
    height: int
    detector: str
    detector_ms: float
    det_x0: tuple[float, ...]
    det_y0: tuple[float, ...]
    det_x1: tuple[float, ...]
    det_y1: tuple[float, ...]
    det_score: tuple[float, ...]
    track_id: tuple[int, ...]
    track_x0: tuple[float, ...]
    track_y0: tuple[float, ...]
    track_x1: tuple[float, ...]
    track_y1: tuple[float, ...]
    track_unseen_s: tuple[float, ...]  # since each track's last detection (0: this frame's)
    target_id: int | None  # the track tracking mode follows, if one is chosen
    skipped: int  # frames that came while the detector was busy, so far (never queued)


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackRequest:
    """The pilot's choice of whom to track, for the tracker: the largest person in view, or the
    one under a pixel of the frame (a click in the camera pane); `stop` lets the target go."""

    TOPIC: ClassVar[str] = "/tracking/request"
    t_ns: int
    choose: Literal["largest", "at", "stop"]
    u_px: float = 0.0
    v_px: float = 0.0


def as_json(cls: type) -> bool:
    """Whether a message class's messages go as JSON wherever every topic goes (`AS_JSON`)."""
    return bool(getattr(cls, "AS_JSON", True))


TOPICS: dict[str, type[Message]] = {cls.TOPIC: cls for cls in (
    Telemetry, MotorCommandSent, FlightState, LinkEvent, LinkHealth, Setpoint, FaultStatus, FaultResiduals, Battery,
    VehicleStatus, AppHealth, ThermalFrame, DutyCycle, MissionStatus, MissionEdit, SessionEvent, LogLine,
    RecorderStatus, SurveyGrid, SurveyStatus, FrontFrame, CameraStats, Detections, TrackRequest)}


def to_jsonable(msg: Any) -> dict[str, Any]:
    """A message as JSON-ready fields; non-finite floats become null (JSON has no NaN), bytes base64
    (as msgspec writes them to the logs)."""

    def clean(v: Any) -> Any:
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, bytes):
            return base64.b64encode(v).decode()
        if isinstance(v, tuple | list):
            return [clean(x) for x in v]
        return v

    return {f.name: clean(getattr(msg, f.name)) for f in dataclasses.fields(msg)}


# The unit a field's name ends in (SI fields are named without one; their class's UNITS says).
_SUFFIX_UNITS = {"_ns": "ns", "_ms": "ms", "_s": "s", "_mm": "mm", "_m": "m", "_mps": "m/s", "_dps": "deg/s",
                 "_g": "g", "_v": "V", "_a": "A", "_mAh": "mAh", "_pct": "%", "_c": "degC", "_bps": "bit/s",
                 "_pps": "packets/s"}


def unit_of(cls: type, name: str) -> str | None:
    """The unit of a message field, for export headers and plots; None for counts, flags and names."""
    units: dict[str, str] = getattr(cls, "UNITS", {})
    if name in units:
        return units[name]
    suffix = "_" + name.rsplit("_", 1)[-1] if "_" in name else ""
    return _SUFFIX_UNITS.get(suffix)


_ENCODER = msgspec.json.Encoder()


def encode_json(msg: Any) -> bytes:
    """`json.dumps(to_jsonable(msg))` as bytes, ten times faster: msgspec writes a dataclass, a
    tuple as an array and a non-finite float as null natively, which is what the recorder needs
    for every message of every topic."""
    return _ENCODER.encode(msg)


def from_jsonable(cls: type, data: dict[str, Any]) -> Any:
    """The message `to_jsonable` made `data` from: arrays back to tuples, and a null where the
    field is a plain float back to NaN. ProtocolError if the fields are not the class's."""
    names, restorers = _fields(cls)
    if data.keys() != names:
        raise ProtocolError(f"{cls.__name__}: expected fields {sorted(names)}, got {sorted(data)}")
    return cls(**{name: restore(data[name]) for name, restore in restorers})


@functools.cache
def _fields(cls: type) -> tuple[frozenset[str], tuple[tuple[str, Callable[[Any], Any]], ...]]:
    """A message class's field names, and how each field's JSON value is restored, worked out once
    per class (a log's reader asks per message)."""
    hints = typing.get_type_hints(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    return frozenset(fields), tuple((name, functools.partial(_restore, hints[name])) for name in fields)


def _restore(tp: Any, v: Any) -> Any:
    if v is None:
        return math.nan if tp is float else None
    if tp is float or tp is int or tp is str or tp is bool:
        return v
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(v)
        except ValueError:
            raise ProtocolError(f"{v!r} is not a {tp.__name__}: one of {[m.value for m in tp]}") from None
    if tp is bytes and isinstance(v, str):
        return base64.b64decode(v)
    if isinstance(v, list):
        args = typing.get_args(tp) if typing.get_origin(tp) is tuple else ()
        items = [args[0]] * len(v) if len(args) == 2 and args[1] is Ellipsis else list(args) or [Any] * len(v)
        return tuple(_restore(a, x) for a, x in zip(items, v, strict=False))
    return v


_SCALARS: dict[Any, dict[str, Any]] = {
    bool: {"type": "boolean"}, int: {"type": "integer"}, float: {"type": ["number", "null"]}, str: {"type": "string"},
    bytes: {"type": "string", "contentEncoding": "base64"}}


def _schema_of(tp: Any) -> dict[str, Any]:
    if tp is type(None):
        return {"type": "null"}
    origin = typing.get_origin(tp)
    if origin is Literal:
        return {"type": "string", "enum": list(typing.get_args(tp))}
    if isinstance(tp, type) and issubclass(tp, enum.StrEnum):
        return {"type": "string", "enum": [m.value for m in tp]}
    if origin in (types.UnionType, typing.Union):
        return {"anyOf": [_schema_of(a) for a in typing.get_args(tp)]}
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": "array", "items": _schema_of(args[0])}
        items = [_schema_of(a) for a in args]
        return {"type": "array", "prefixItems": items, "minItems": len(args), "maxItems": len(args)}
    return _SCALARS.get(tp, {})


def json_schema(cls: type) -> dict[str, Any]:
    """JSON Schema of a message class from its field types (the recorder's and the API's schema)."""
    hints = typing.get_type_hints(cls)
    props = {f.name: _schema_of(hints[f.name]) for f in dataclasses.fields(cls)}
    return {"title": cls.__name__, "type": "object", "properties": props, "required": list(props)}
