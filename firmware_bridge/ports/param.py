"""The param port: the vehicle's parameters (TOC, read, write, extended types) and the value-updated
packets the vehicle sends when it changes one itself."""

from __future__ import annotations

import errno
import struct
from dataclasses import dataclass

from firmware_bridge.ports import Reply
from firmware_bridge.ports.toc import Toc
from protocols.crtp import ParamChannel, ParamMisc, Port

READ_ONLY = 0x40  # type byte flags, as the firmware's param TOC sets them
EXTENDED = 0x10


@dataclass
class Param:
    name: str
    type_byte: int  # low nibble the type, EXTENDED, READ_ONLY
    fmt: str
    value: float
    persistent: bool = False


class Params:
    """The vehicle's parameter values; the vehicle's own changes queue a value-updated push."""

    def __init__(self, params: list[Param]) -> None:
        self.items = params
        self._by_name = {p.name: (i, p) for i, p in enumerate(params)}
        self.pushes: list[bytes] = []

    def __getitem__(self, name: str) -> float:
        return self._by_name[name][1].value

    def power_on(self, name: str, value: float) -> None:
        """A persistent param's value at power-on, as the vehicle kept it (nobody to tell yet)."""
        self._by_name[name][1].value = value

    def set_here(self, name: str, value: float) -> None:
        """The vehicle changes one of its params: the host hears it."""
        ident, p = self._by_name[name]
        if p.value != value:
            p.value = value
            self.pushes.append(struct.pack("<BH", ParamMisc.VALUE_UPDATED, ident) + struct.pack(p.fmt, value))


class ParamPort:
    def __init__(self, params: Params) -> None:
        self.params = params
        self.toc = Toc(Port.PARAM, [(p.name, p.type_byte) for p in params.items])

    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        if channel == ParamChannel.TOC:
            return self.toc.handle(payload)
        if channel == ParamChannel.READ:
            return self._read(payload)
        if channel == ParamChannel.WRITE:
            return self._write(payload)
        if channel == ParamChannel.MISC and payload[0] == ParamMisc.GET_EXTENDED_TYPE_V2:
            return self._extended_type(payload)
        return []

    def _read(self, d: bytes) -> list[Reply]:
        """[id] -> [id, status, value]"""
        ident = struct.unpack("<H", d[:2])[0]
        if ident >= len(self.params.items):
            return [(Port.PARAM, ParamChannel.READ, d[:2] + bytes([errno.ENOENT]))]
        p = self.params.items[ident]
        return [(Port.PARAM, ParamChannel.READ, d[:2] + b"\0" + struct.pack(p.fmt, p.value))]

    def _write(self, d: bytes) -> list[Reply]:
        """[id, value] -> the same echoed; a read-only param gets no reply (as the firmware does)."""
        ident = struct.unpack("<H", d[:2])[0]
        if ident >= len(self.params.items) or self.params.items[ident].type_byte & READ_ONLY:
            return []
        p = self.params.items[ident]
        (value,) = struct.unpack(p.fmt, d[2:2 + struct.calcsize(p.fmt)])
        p.value = value
        return [(Port.PARAM, ParamChannel.WRITE, d[:2] + struct.pack(p.fmt, value))]

    def _extended_type(self, d: bytes) -> list[Reply]:
        ident = struct.unpack("<H", d[1:3])[0]
        if ident >= len(self.params.items):
            return [(Port.PARAM, ParamChannel.MISC, d[:3] + bytes([errno.ENOENT]))]
        return [(Port.PARAM, ParamChannel.MISC, d[:3] + bytes([0, 1 if self.params.items[ident].persistent else 0]))]
