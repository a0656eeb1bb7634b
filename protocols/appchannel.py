"""BEAVIS messages on the Crazyflie app channel (CRTP port 13, channel 2): at most 30 bytes, a
type byte first, little-endian fields.

The host drives the motors with `MotorCommand`s at the control rate; the vehicle answers with
`StatusReply`, and streams the thermal camera as `ThermalFrameChunk`s. `decode` raises
`ProtocolError`, and only that, on anything malformed.
"""

from __future__ import annotations

import dataclasses
import math
import struct
import zlib
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar

import numpy as np

from protocols.errors import ProtocolError

MTU = 30


class _Message:
    """Common encode/decode for fixed-layout messages: `TYPE` byte then `_FMT` fields."""

    TYPE: ClassVar[int]
    _FMT: ClassVar[str]

    def _fields(self) -> tuple:
        return tuple(getattr(self, f.name) for f in dataclasses.fields(self))  # type: ignore[arg-type]

    def encode(self) -> bytes:
        self.validate()
        try:
            return bytes([self.TYPE]) + struct.pack("<" + self._FMT, *self._fields())
        except struct.error as exc:
            raise ProtocolError(f"{type(self).__name__}: {exc}") from None

    @classmethod
    def _decode(cls, body: bytes) -> _Message:
        size = struct.calcsize("<" + cls._FMT)
        if len(body) != size:
            raise ProtocolError(f"{cls.__name__} takes {size + 1} bytes, got {len(body) + 1}")
        msg = cls(*struct.unpack("<" + cls._FMT, body))
        msg.validate()
        return msg

    def validate(self) -> None:
        """Raise ProtocolError if a field is out of range."""


def _u16(name: str, value: int) -> None:
    if not (isinstance(value, int) and 0 <= value <= 0xFFFF):
        raise ProtocolError(f"{name} must be a u16, got {value!r}")


@dataclass(frozen=True)
class MotorCommand(_Message):
    """PWM for M1..M4 (u16); `seq` wraps at 65536; flags: see FLAG_*."""

    TYPE: ClassVar[int] = 0x01
    _FMT: ClassVar[str] = "HB4H"
    FLAG_EMERGENCY: ClassVar[int] = 0x01

    seq: int
    flags: int
    m1: int
    m2: int
    m3: int
    m4: int

    def validate(self) -> None:
        _u16("seq", self.seq)
        if not (isinstance(self.flags, int) and 0 <= self.flags <= 0xFF):
            raise ProtocolError(f"flags must be a u8, got {self.flags!r}")
        for i, m in enumerate((self.m1, self.m2, self.m3, self.m4), 1):
            _u16(f"m{i}", m)

    @property
    def pwm(self) -> tuple[int, int, int, int]:
        return self.m1, self.m2, self.m3, self.m4


@dataclass(frozen=True)
class _SeqCommand(_Message):
    """A command that carries only its sequence number."""

    _FMT: ClassVar[str] = "H"
    seq: int

    def validate(self) -> None:
        _u16("seq", self.seq)


@dataclass(frozen=True)
class Arm(_SeqCommand):
    TYPE: ClassVar[int] = 0x02


@dataclass(frozen=True)
class Disarm(_SeqCommand):
    TYPE: ClassVar[int] = 0x03


@dataclass(frozen=True)
class EmergencyStop(_SeqCommand):
    TYPE: ClassVar[int] = 0x04


@dataclass(frozen=True)
class FaultInject(_Message):
    """The paper's "wireless command to disable a single motor": motor 1..4 keeps `health` of its
    thrust (0 = stopped); motor 0 clears every injected fault."""

    TYPE: ClassVar[int] = 0x05
    _FMT: ClassVar[str] = "Be"
    motor: int
    health: float

    def validate(self) -> None:
        if not (isinstance(self.motor, int) and 0 <= self.motor <= 4):
            raise ProtocolError(f"motor must be 1..4 (0 clears), got {self.motor!r}")
        if not (isinstance(self.health, float | int) and math.isfinite(self.health) and 0.0 <= self.health <= 1.0):
            raise ProtocolError(f"health must be within 0..1, got {self.health!r}")


@dataclass(frozen=True)
class StatusReply(_Message):
    """The vehicle's answer to every arm, disarm, stop and fault injection (on the bus, `messages.VehicleStatus`)."""

    TYPE: ClassVar[int] = 0x10
    _FMT: ClassVar[str] = "BBBHH"
    armed: int
    watchdog_tripped: int
    motor_enable_mask: int
    last_seq: int
    firmware_version: int  # major << 8 | minor

    def validate(self) -> None:
        for name in ("armed", "watchdog_tripped"):
            if getattr(self, name) not in (0, 1):
                raise ProtocolError(f"{name} must be 0 or 1, got {getattr(self, name)!r}")
        if not (isinstance(self.motor_enable_mask, int) and 0 <= self.motor_enable_mask <= 0x0F):
            raise ProtocolError(f"motor_enable_mask has four bits, got {self.motor_enable_mask!r}")
        _u16("last_seq", self.last_seq)
        _u16("firmware_version", self.firmware_version)


class ThermalState(IntEnum):
    """The app's thermal camera (log variable `beavis.thermal`; the app's `enum beavis_thermal_state`,
    firmware_bridge/app/src/thermal.h, checked against this by a test). Past STARTING, an error: the
    app sends no frame while it lasts."""

    OK = 0
    OFF = 1  # no camera fitted
    STARTING = 2
    I2C_ERROR = 3  # the sensor does not answer
    BAD_EEPROM = 4  # its calibration cannot be a real one
    STUCK = 5  # no new subpage, or the same one again
    BAD_FRAME = 6  # a subpage whose temperatures cannot be right

    @property
    def is_error(self) -> bool:
        return self > ThermalState.STARTING

    @classmethod
    def name_of(cls, value: int) -> str:
        """The state's name in lower case, or what a newer app sent that this station does not know."""
        try:
            return cls(value).name.lower()
        except ValueError:
            return f"unknown ({value})"


THERMAL_SHAPE = (24, 32)  # MLX90640: 24 rows of 32 pixels
THERMAL_FOV_DEG = (75.0, 110.0)  # MLX90640BAA's field of view along its rows (body x) and across (body y)


def thermal_rays(subpixels: int = 1, fov_deg: tuple[float, float] = THERMAL_FOV_DEG) -> np.ndarray:
    """What a frame's pixel means: the camera's line of sight through it, in the body frame per
    metre of depth below it, (24 k, 32 k, 2) for k sub-pixels a side; rows from the front (+x) back,
    columns from the left (+y) to the right. The emulated camera images through these and the
    station's map projects through the same."""
    rows, cols = THERMAL_SHAPE
    along, across = (math.tan(math.radians(f / 2.0)) for f in fov_deg)
    r = (np.arange(rows * subpixels) + 0.5) / (rows * subpixels)  # 0..1 from the front edge
    c = (np.arange(cols * subpixels) + 0.5) / (cols * subpixels)  # 0..1 from the left edge
    dx, dy = np.meshgrid(along * (1.0 - 2.0 * r), across * (1.0 - 2.0 * c), indexing="ij")
    return np.stack([dx, dy], axis=-1)
_CHUNK_HEAD = "HBBI"
CHUNK_PAYLOAD = MTU - 1 - struct.calcsize("<" + _CHUNK_HEAD)  # 21 bytes


@dataclass(frozen=True)
class ThermalFrameChunk:
    """One slice of a thermal frame: `index` of `count`, `crc` the CRC-32 of the whole frame."""

    TYPE: ClassVar[int] = 0x20
    frame_id: int
    index: int
    count: int
    crc: int
    payload: bytes

    def validate(self) -> None:
        _u16("frame_id", self.frame_id)
        if not (0 < self.count <= 0xFF and 0 <= self.index < self.count):
            raise ProtocolError(f"chunk index {self.index} of {self.count} is not a chunk")
        if not 0 <= self.crc <= 0xFFFFFFFF:
            raise ProtocolError(f"crc must be a u32, got {self.crc!r}")
        if not 0 < len(self.payload) <= CHUNK_PAYLOAD:
            raise ProtocolError(f"a chunk carries 1..{CHUNK_PAYLOAD} bytes, got {len(self.payload)}")

    def encode(self) -> bytes:
        self.validate()
        head = struct.pack("<" + _CHUNK_HEAD, self.frame_id, self.index, self.count, self.crc)
        return bytes([self.TYPE]) + head + bytes(self.payload)

    @classmethod
    def _decode(cls, body: bytes) -> ThermalFrameChunk:
        head = struct.calcsize("<" + _CHUNK_HEAD)
        if len(body) <= head:
            raise ProtocolError(f"ThermalFrameChunk needs more than {head + 1} bytes, got {len(body) + 1}")
        frame_id, index, count, crc = struct.unpack("<" + _CHUNK_HEAD, body[:head])
        msg = cls(frame_id, index, count, crc, bytes(body[head:]))
        msg.validate()
        return msg


AppMessage = MotorCommand | Arm | Disarm | EmergencyStop | FaultInject | StatusReply | ThermalFrameChunk
_BY_TYPE: dict[int, Any] = {
    c.TYPE: c for c in (MotorCommand, Arm, Disarm, EmergencyStop, FaultInject, StatusReply, ThermalFrameChunk)
}


def decode(data: bytes) -> AppMessage:
    """One app-channel payload -> its message."""
    if not 1 <= len(data) <= MTU:
        raise ProtocolError(f"an app-channel message is 1..{MTU} bytes, got {len(data)}")
    cls = _BY_TYPE.get(data[0])
    if cls is None:
        raise ProtocolError(f"unknown app-channel message type 0x{data[0]:02x}")
    return cls._decode(bytes(data[1:]))


# --- thermal frames ----------------------------------------------------------------------------


_FRAME_HEAD = "<hH"  # the frame's coldest pixel (centi-degrees C), the step of one code (milli-degrees C)
THERMAL_FRAME_BYTES = struct.calcsize(_FRAME_HEAD) + THERMAL_SHAPE[0] * THERMAL_SHAPE[1]  # 772: 37 chunks
THERMAL_MAX_STEP_C = 0.5  # the coarsest code step, reached when a frame spans 127.5 C (the sensor is good to +-1 C)


def thermal_chunks(frame_id: int, celsius: np.ndarray) -> list[ThermalFrameChunk]:
    """A 32x24 frame (deg C) as chunks: the wire form's definition, which the vehicle's app implements in
    C (firmware_bridge/app/src/thermal.c, held to this byte for byte by a test). One byte a pixel,
    row-major: each pixel's code counts steps up from the frame's coldest pixel, the step the frame's
    range over 255 (0.16 C for a 40 C range), never coarser than THERMAL_MAX_STEP_C: a wider range is
    clipped at its top. 37 chunks a frame instead of the 74 of int16 pixels, so 4 frames/s take a fifth of a 250 kbps
    radio (docs/BENCHMARKS.md), at a resolution well under the sensor's +-1 C."""
    frame = np.asarray(celsius, dtype=float)
    if frame.shape != THERMAL_SHAPE or not np.all(np.isfinite(frame)):
        raise ProtocolError(f"a thermal frame is {THERMAL_SHAPE} finite temperatures, got shape {frame.shape}")
    lo_cc = int(np.clip(np.floor(frame.min() * 100.0), -32768, 32767))
    span_c = float(frame.max()) - lo_cc / 100.0
    step_mc = int(min(max(np.ceil(span_c / 255.0 * 1000.0), 1), THERMAL_MAX_STEP_C * 1000))
    codes = np.clip(np.rint((frame - lo_cc / 100.0) / (step_mc / 1000.0)), 0, 255).astype(np.uint8)
    raw = struct.pack(_FRAME_HEAD, lo_cc, step_mc) + codes.tobytes()
    crc = zlib.crc32(raw)
    pieces = [raw[i : i + CHUNK_PAYLOAD] for i in range(0, len(raw), CHUNK_PAYLOAD)]
    return [ThermalFrameChunk(frame_id & 0xFFFF, i, len(pieces), crc, p) for i, p in enumerate(pieces)]


def _thermal_frame(raw: bytes) -> np.ndarray:
    lo_cc, step_mc = struct.unpack_from(_FRAME_HEAD, raw)
    codes = np.frombuffer(raw, dtype=np.uint8, offset=struct.calcsize(_FRAME_HEAD)).reshape(THERMAL_SHAPE)
    return lo_cc / 100.0 + codes * (step_mc / 1000.0)


class ThermalReassembler:
    """Collects chunks into frames; a frame is given out only whole and with its CRC right.

    A new frame id abandons the one in progress (counted in `dropped`), as does a bad CRC.
    """

    def __init__(self) -> None:
        self.frame_id: int | None = None
        self.parts: dict[int, bytes] = {}
        self.count = 0
        self.crc = 0
        self.dropped = 0

    def feed(self, chunk: ThermalFrameChunk) -> tuple[int, np.ndarray] | None:
        if chunk.frame_id != self.frame_id or chunk.count != self.count or chunk.crc != self.crc:
            if self.parts:
                self.dropped += 1
            self.frame_id, self.count, self.crc, self.parts = chunk.frame_id, chunk.count, chunk.crc, {}
        self.parts[chunk.index] = chunk.payload
        if len(self.parts) < self.count:
            return None
        raw = b"".join(self.parts[i] for i in range(self.count))
        frame_id = self.frame_id
        self.frame_id, self.parts = None, {}
        if zlib.crc32(raw) != self.crc or len(raw) != THERMAL_FRAME_BYTES:
            self.dropped += 1
            return None
        return frame_id, _thermal_frame(raw)
