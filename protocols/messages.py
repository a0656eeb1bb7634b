"""Typed messages of the topic bus (docs/BUS.md). One module holds them all; each names its topic.

Times: `t_ns` is the ground station's monotonic clock at publication (the MCAP log time),
`t_vehicle_ms` the vehicle's log timestamp where it stamped one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True, slots=True)
class Telemetry:
    """The 100 Hz log block: the raw sensors the flight core reads (one vehicle)."""

    TOPIC: ClassVar[str] = "/vehicle/telemetry"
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


@dataclass(frozen=True, slots=True)
class MotorCommandSent:
    """What the control loop sent, and how long after the telemetry that caused it."""

    TOPIC: ClassVar[str] = "/flight/motor_command"
    t_ns: int
    seq: int
    pwm: tuple[int, int, int, int]
    tick_latency_ns: int


@dataclass(frozen=True, slots=True)
class FlightState:
    """The estimator's state and the controller's mode (one vehicle)."""

    TOPIC: ClassVar[str] = "/flight/state"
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


@dataclass(frozen=True, slots=True)
class LinkEvent:
    TOPIC: ClassVar[str] = "/link/event"
    t_ns: int
    uri: str
    connected: bool
    reason: str


@dataclass(frozen=True, slots=True)
class LinkHealth:
    """Once a second: traffic both ways, loss and round trip, and the share of a 250 kbps radio.

    The radio share counts each packet's CRTP bytes plus an assumed 10 bytes of Crazyradio ESB
    framing (preamble, address, control field, CRC) and the acknowledgement that carries the
    downlink."""

    TOPIC: ClassVar[str] = "/link/health"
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
