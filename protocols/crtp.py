"""CRTP constants and header helpers (the vehicle side needs them; the host uses cflib's CRTPPacket).

Header byte: port in bits 7..4, link bits 3..2 (cflib sets both), channel in bits 1..0; payload at
most 30 bytes.
"""

from __future__ import annotations

from enum import IntEnum

from protocols.errors import ProtocolError

MAX_PAYLOAD = 30
LINK_BITS = 0x0C
# The Crazyradio's air: a packet costs its bytes and this much more (preamble, address, packet
# control, CRC), at 250 kbps; what the station counts (link/health.py) and the emulated shared
# radio spends (firmware_bridge/udp_server.py).
ESB_OVERHEAD_BYTES = 10
RADIO_BPS = 250_000


class Port(IntEnum):
    CONSOLE = 0
    PARAM = 2
    COMMANDER = 3
    MEM = 4
    LOG = 5
    LOCALIZATION = 6
    GENERIC_SETPOINT = 7
    HIGH_LEVEL_SETPOINT = 8
    SUPERVISOR = 9
    PLATFORM = 13
    LINK = 15


class PlatformChannel(IntEnum):
    COMMAND = 0
    VERSION = 1
    APP = 2


class LinkChannel(IntEnum):
    ECHO = 0
    SOURCE = 1
    SINK = 2


class VersionCommand(IntEnum):
    """First byte on the platform port's version channel (cflib's VERSION_GET_*)."""

    GET_PROTOCOL = 0
    GET_FIRMWARE = 1


class TocCommand(IntEnum):
    """First byte on a TOC channel (log and param ports; cflib's CMD_TOC_* / CMD_GET_*_V2)."""

    ELEMENT = 0
    INFO = 1
    ITEM_V2 = 2
    INFO_V2 = 3


class LogChannel(IntEnum):
    TOC = 0
    SETTINGS = 1
    LOGDATA = 2


class LogCommand(IntEnum):
    """First byte on the log settings channel (cflib's CMD_*_BLOCK / CMD_*_LOGGING)."""

    CREATE_BLOCK = 0
    APPEND_BLOCK = 1
    DELETE_BLOCK = 2
    START_LOGGING = 3
    STOP_LOGGING = 4
    RESET_LOGGING = 5
    CREATE_BLOCK_V2 = 6
    APPEND_BLOCK_V2 = 7


class ParamChannel(IntEnum):
    TOC = 0
    READ = 1
    WRITE = 2
    MISC = 3


class ParamMisc(IntEnum):
    """First byte on the param misc channel (cflib's MISC_*)."""

    SETBYNAME = 0
    VALUE_UPDATED = 1
    GET_EXTENDED_TYPE = 2
    PERSISTENT_STORE = 3
    PERSISTENT_GET_STATE = 4
    PERSISTENT_CLEAR = 5
    GET_DEFAULT_VALUE = 6
    GET_EXTENDED_TYPE_V2 = 7
    GET_DEFAULT_VALUE_V2 = 8


class MemChannel(IntEnum):
    INFO = 0
    READ = 1
    WRITE = 2


class MemCommand(IntEnum):
    """First byte on the memory port's info channel (cflib's CMD_INFO_*)."""

    VER = 0
    NBR = 1
    DETAILS = 2


def header(port: int, channel: int) -> int:
    """The header byte for a port and channel, link bits set as cflib sets them."""
    if not 0 <= port <= 15:
        raise ProtocolError(f"CRTP port must be 0..15, got {port}")
    if not 0 <= channel <= 3:
        raise ProtocolError(f"CRTP channel must be 0..3, got {channel}")
    return (port << 4) | LINK_BITS | channel


def split_header(byte: int) -> tuple[int, int]:
    """(port, channel) of a header byte."""
    if not 0 <= byte <= 0xFF:
        raise ProtocolError(f"a CRTP header is one byte, got {byte}")
    return byte >> 4, byte & 0x03


def is_null(byte: int) -> bool:
    """The radio's poll packet (port 15, channel 3), which carries nothing."""
    return (byte & 0xF3) == 0xF3


def packet(port: int, channel: int, payload: bytes) -> bytes:
    """Header and payload as one datagram (the UDP driver's framing)."""
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"CRTP payload is at most {MAX_PAYLOAD} bytes, got {len(payload)}")
    return bytes([header(port, channel)]) + bytes(payload)


def parse(datagram: bytes) -> tuple[int, int, bytes]:
    """(port, channel, payload) of one datagram."""
    if not 1 <= len(datagram) <= MAX_PAYLOAD + 1:
        raise ProtocolError(f"a CRTP packet is 1..{MAX_PAYLOAD + 1} bytes, got {len(datagram)}")
    port, channel = split_header(datagram[0])
    return port, channel, bytes(datagram[1:])
