"""The AI-deck's CPX packets on its Wi-Fi TCP socket, and the image frames its Wi-Fi image streamer
sends in them (Bitcraze's aideck-gap8-examples, `wifi-img-streamer` and its `opencv-viewer.py`).

A CPX packet on the socket: a little-endian `uint16` length (the data's plus 2), a routing byte
(destination, source, last-packet flag), a function byte, then at most 1020 data bytes. A frame:
one 11-byte header packet (magic 0xBC, width, height, depth, format, size), then data packets until
`size` bytes have come.

cflib ships CPX classes too, but only the station's link may import cflib, and both sides (the
emulated deck and the station) need these bytes; what cflib lacks is what a station must have on a
lossy socket: bounded sizes, a stream decoder fed in any pieces, and one error type on garbage.
Every decoder here raises `ProtocolError`, with a `reason` a link counts it under.
"""

from __future__ import annotations

import struct
from collections import Counter
from dataclasses import dataclass
from enum import IntEnum

from protocols.errors import ProtocolError

# The deck's camera, Himax HM01B0 behind its lens: Bitcraze's AI-deck camera module datasheet gives
# a field of view of 87 deg horizontally and vertically (115 deg diagonally) over its 324 x 324 array.
HM01B0_FOV_DEG = 87.0
MAX_DATA = 1020  # data bytes in one packet, as the deck's ESP32 forwards them
MAGIC = 0xBC
HEADER = struct.Struct("<BHHBBI")  # magic, width, height, depth, format, size
MAX_SIDE = 1024  # pixels; the HM01B0 gives 324
MAX_FRAME_BYTES = 1 << 19  # a frame bigger than this is refused before any of it is kept


class Target(IntEnum):
    STM32 = 1
    ESP32 = 2
    WIFI_HOST = 3
    GAP8 = 4


class Function(IntEnum):
    SYSTEM = 1
    CONSOLE = 2
    CRTP = 3
    WIFI_CTRL = 4
    APP = 5
    TEST = 14
    BOOTLOADER = 15


class Format(IntEnum):
    RAW = 0
    JPEG = 1


@dataclass(frozen=True)
class Packet:
    """One CPX packet as it crosses the socket."""

    destination: int
    source: int
    function: int
    data: bytes
    last: bool = True

    def encode(self) -> bytes:
        if not 0 < len(self.data) <= MAX_DATA:  # (the stock viewer cannot take an empty packet)
            raise ProtocolError(f"a CPX packet carries 1..{MAX_DATA} data bytes, not {len(self.data)}", "oversized")
        for name, value, top in (("destination", self.destination, 7), ("source", self.source, 7),
                                 ("function", self.function, 63)):
            if not 0 <= value <= top:
                raise ProtocolError(f"CPX {name} must be 0..{top}, got {value}")
        routing = self.destination | self.source << 3 | int(self.last) << 6
        return struct.pack("<HBB", len(self.data) + 2, routing, self.function) + self.data


class PacketStream:
    """CPX packets out of a byte stream fed in whatever pieces the socket gives.

    A length out of bounds or a function byte of another CPX version raises ProtocolError (after
    the packets before it have been handed out, by the next `feed`); the stream has then lost its
    framing, and the caller must drop the connection.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._broken: ProtocolError | None = None

    @property
    def broken(self) -> ProtocolError | None:
        """Why the stream lost its framing, once it has (the packets before it were handed out)."""
        return self._broken

    def feed(self, data: bytes) -> list[Packet]:
        if self._broken is not None:
            raise self._broken
        self._buf += data
        out: list[Packet] = []
        while len(self._buf) >= 4:
            length, routing, function = struct.unpack_from("<HBB", self._buf)
            if not 2 <= length <= MAX_DATA + 2:  # (the deck's GAP8 may send an empty one after a frame)
                self._broken = ProtocolError(f"CPX packet length {length} is outside 2..{MAX_DATA + 2}", "framing")
            elif function >> 6:
                self._broken = ProtocolError(f"CPX version {function >> 6} is not 0", "framing")
            if self._broken is not None:
                self._buf.clear()
                if out:
                    return out
                raise self._broken
            if len(self._buf) < 2 + length:
                break
            out.append(Packet(routing & 7, routing >> 3 & 7, function & 63, bytes(self._buf[4:2 + length]),
                              bool(routing & 0x40)))
            del self._buf[:2 + length]
        return out


@dataclass(frozen=True)
class ImageHeader:
    width: int
    height: int
    depth: int
    format: Format
    size: int

    def encode(self) -> bytes:
        return HEADER.pack(MAGIC, self.width, self.height, self.depth, self.format, self.size)

    @classmethod
    def decode(cls, data: bytes) -> ImageHeader:
        if len(data) != HEADER.size:
            raise ProtocolError(f"an image header is {HEADER.size} bytes, got {len(data)}", "not_a_header")
        magic, width, height, depth, fmt, size = HEADER.unpack(data)
        if magic != MAGIC:
            raise ProtocolError(f"image header magic 0x{magic:02X}, not 0x{MAGIC:02X}", "bad_magic")
        if not (0 < width <= MAX_SIDE and 0 < height <= MAX_SIDE and depth in (1, 2, 3)):
            raise ProtocolError(f"an image of {width}x{height}x{depth} is not one a camera sends", "bad_header")
        if fmt not in iter(Format):
            raise ProtocolError(f"image format {fmt} is neither raw (0) nor JPEG (1)", "bad_header")
        if not 0 < size <= MAX_FRAME_BYTES or (fmt == Format.RAW and size != width * height * depth):
            raise ProtocolError(f"an image of {size} bytes for {width}x{height}x{depth} "
                                f"({Format(fmt).name}) is refused", "oversized")
        return cls(width, height, depth, Format(fmt), size)


@dataclass(frozen=True)
class Image:
    """One whole frame: its header and exactly `header.size` bytes (raw pixels or a JPEG file)."""

    header: ImageHeader
    data: bytes


def image_packets(header: ImageHeader, data: bytes, source: int = Target.GAP8,
                  destination: int = Target.WIFI_HOST) -> list[Packet]:
    """A frame as the streamer sends it: its header, then its bytes in packets of MAX_DATA."""
    if len(data) != header.size:
        raise ProtocolError(f"the header says {header.size} bytes, the image has {len(data)}")
    parts = [header.encode()] + [data[i:i + MAX_DATA] for i in range(0, len(data), MAX_DATA)]
    return [Packet(destination, source, Function.APP, part) for part in parts]


class FrameAssembler:
    """Whole frames out of CPX packets, as the stock viewer reads them: a header, then data.

    `add` returns a frame when its last byte comes, else None. What it cannot use it drops and
    counts in `dropped` by reason (`last_error` says the latest in words), rather than raising:
    one packet can end one frame and refuse the next, and a link wants both counted. Dropped: a
    packet that is not a header where one must be (`not_a_header`, `bad_magic`), a header it
    refuses (`bad_header`, `oversized`), a frame cut off (`truncated`: data past its size, or a
    header mid-frame, that is a packet of a header's size and magic unless it is exactly the bytes
    the frame still lacks), and packets of another CPX function (`not_an_image`).
    """

    def __init__(self) -> None:
        self._header: ImageHeader | None = None
        self._data = bytearray()
        self.dropped: Counter[str] = Counter()
        self.last_error = ""

    def add(self, packet: Packet) -> Image | None:
        if packet.function != Function.APP:
            self._drop(ProtocolError(f"CPX function {packet.function} on the image stream", "not_an_image"))
            return None
        if not packet.data:
            return None
        if self._header is None:
            self._start(packet.data)
            return None
        left = self._header.size - len(self._data)
        if len(packet.data) > left or (_looks_like_a_header(packet.data) and left != len(packet.data)):
            self._drop(ProtocolError(f"a frame cut off after {len(self._data)} of {self._header.size} bytes",
                                     "truncated"))
            self._header = None
            if _looks_like_a_header(packet.data):
                self._start(packet.data)
            return None
        self._data += packet.data
        if len(self._data) < self._header.size:
            return None
        image = Image(self._header, bytes(self._data))
        self._header = None
        return image

    def _start(self, data: bytes) -> None:
        self._data.clear()
        try:
            self._header = ImageHeader.decode(data)
        except ProtocolError as exc:
            self._drop(exc)

    def _drop(self, exc: ProtocolError) -> None:
        self.dropped[exc.reason] += 1
        self.last_error = str(exc)


def _looks_like_a_header(data: bytes) -> bool:
    return len(data) == HEADER.size and data[0] == MAGIC
