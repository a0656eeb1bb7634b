"""The telemetry log blocks the ground station asks the vehicle for, and their byte layout.

A log data packet (CRTP port 5, channel 2) is `[block id, timestamp u24 LE ms, values LE]` with at
most 26 value bytes. Floats are fetched as fp16 where the precision allows (the firmware converts):
gyro in deg/s and acceleration in g lose nothing the flight core needs at 0.1 % resolution.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import IntEnum

from protocols.errors import ProtocolError

MAX_VALUE_BYTES = 26


class LogType(IntEnum):
    """Crazyflie log variable types."""

    U8 = 1
    U16 = 2
    U32 = 3
    I8 = 4
    I16 = 5
    I32 = 6
    FLOAT = 7
    FP16 = 8


FORMAT = {LogType.U8: "B", LogType.U16: "H", LogType.U32: "I", LogType.I8: "b", LogType.I16: "h",
          LogType.I32: "i", LogType.FLOAT: "f", LogType.FP16: "e"}

# The C type names cflib gives log and param variables.
CTYPE = {LogType.U8: "uint8_t", LogType.U16: "uint16_t", LogType.U32: "uint32_t", LogType.I8: "int8_t",
         LogType.I16: "int16_t", LogType.I32: "int32_t", LogType.FLOAT: "float", LogType.FP16: "FP16"}

# What each type can hold (a float's finite range); the firmware saturates to it, the station checks against it.
VALUE_RANGE: dict[str, tuple[float, float]] = {
    "uint8_t": (0, 255), "uint16_t": (0, 65535), "uint32_t": (0, 2**32 - 1),
    "int8_t": (-128, 127), "int16_t": (-32768, 32767), "int32_t": (-(2**31), 2**31 - 1),
    "float": (-3.4e38, 3.4e38), "FP16": (-65504, 65504),
}
FLOAT_CTYPES = frozenset({"float", "double", "FP16"})  # every other C type holds whole numbers only


@dataclass(frozen=True)
class LogVar:
    name: str  # group.name, as in the firmware's log TOC
    stored: LogType  # how the firmware keeps it
    fetch: LogType  # how it travels

    @property
    def entry_type(self) -> int:
        """The type byte of a create-block entry: stored << 4 | fetch."""
        return (self.stored << 4) | self.fetch


@dataclass(frozen=True)
class Layout:
    """The variables of one log block, in order."""

    name: str
    variables: tuple[LogVar, ...]

    def __post_init__(self) -> None:
        if self.size > MAX_VALUE_BYTES:
            raise ValueError(f"log block {self.name} needs {self.size} bytes, more than {MAX_VALUE_BYTES}")

    @property
    def fmt(self) -> str:
        return "<" + "".join(FORMAT[v.fetch] for v in self.variables)

    @property
    def size(self) -> int:
        return struct.calcsize("<" + "".join(FORMAT[v.fetch] for v in self.variables))

    def encode(self, block_id: int, timestamp_ms: int, values: dict[str, float]) -> bytes:
        """A log data payload (the vehicle side)."""
        try:
            body = struct.pack(self.fmt, *(values[v.name] for v in self.variables))
        except KeyError as exc:
            raise ProtocolError(f"log block {self.name}: no value for {exc.args[0]}") from None
        except struct.error as exc:
            raise ProtocolError(f"log block {self.name}: {exc}") from None
        return bytes([block_id & 0xFF]) + (timestamp_ms & 0xFFFFFF).to_bytes(3, "little") + body

    def decode(self, payload: bytes) -> tuple[int, int, dict[str, float]]:
        """(block id, timestamp ms, values by name) of a log data payload."""
        if len(payload) != 4 + self.size:
            raise ProtocolError(f"log block {self.name} data is {4 + self.size} bytes, got {len(payload)}")
        values = struct.unpack(self.fmt, payload[4:])
        for v, x in zip(self.variables, values, strict=True):
            if v.fetch in (LogType.FLOAT, LogType.FP16) and not math.isfinite(x):
                raise ProtocolError(f"log block {self.name}: {v.name} is {x}")
        named = {v.name: x for v, x in zip(self.variables, values, strict=True)}
        return payload[0], int.from_bytes(payload[1:4], "little"), named


F, H = LogType.FLOAT, LogType.FP16

# 100 Hz: everything the estimator, the controller and the fault monitor read (17 bytes).
FAST = Layout("beavis_fast", (
    LogVar("gyro.z", F, H),
    LogVar("acc.x", F, H),
    LogVar("acc.y", F, H),
    LogVar("acc.z", F, H),
    LogVar("range.zrange", LogType.U16, LogType.U16),
    LogVar("motion.deltaX", LogType.I16, LogType.I16),
    LogVar("motion.deltaY", LogType.I16, LogType.I16),
    LogVar("motion.squal", LogType.U8, LogType.U8),
    LogVar("beavis.seq", LogType.U16, LogType.U16),  # last MotorCommand applied: round-trip time
))

# 10 Hz: battery, state, the motor PWM echo, the app's own counters (19 bytes).
SLOW = Layout("beavis_slow", (
    LogVar("pm.vbat", F, H),
    LogVar("pm.state", LogType.I8, LogType.I8),
    LogVar("pm.batteryLevel", LogType.U8, LogType.U8),
    LogVar("motor.m1", LogType.U16, LogType.U16),
    LogVar("motor.m2", LogType.U16, LogType.U16),
    LogVar("motor.m3", LogType.U16, LogType.U16),
    LogVar("motor.m4", LogType.U16, LogType.U16),
    LogVar("supervisor.info", LogType.U16, LogType.U16),
    LogVar("beavis.malformed", LogType.U32, LogType.U32),  # app-channel packets the app ignored
    LogVar("beavis.thermal", LogType.U8, LogType.U8),  # its thermal camera: protocols.appchannel.ThermalState
))
