"""A table of contents as the log and param ports serve it (TOC v2: 16-bit ids, CRC for caching)."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence

from firmware_bridge.ports import Reply
from protocols.crtp import TocCommand


class Toc:
    """Entries `(group.name, type byte)`; answers TOC info and item requests on channel 0."""

    def __init__(self, port: int, entries: Sequence[tuple[str, int]], limits: bytes = b"") -> None:
        self.port = port
        self.entries = list(entries)
        self.limits = limits  # appended to the info reply (the log port's block and variable limits)
        self.crc = zlib.crc32("".join(f"{name}:{type_byte}" for name, type_byte in self.entries).encode())

    def handle(self, payload: bytes) -> list[Reply]:
        if payload[0] == TocCommand.INFO_V2:
            return [(self.port, 0, struct.pack("<BHI", TocCommand.INFO_V2, len(self.entries), self.crc) + self.limits)]
        if payload[0] == TocCommand.ITEM_V2:
            ident = struct.unpack("<H", payload[1:3])[0]
            if ident >= len(self.entries):
                return []
            name, type_byte = self.entries[ident]
            group, short = name.split(".")
            item = bytes([type_byte]) + group.encode() + b"\0" + short.encode() + b"\0"
            return [(self.port, 0, struct.pack("<BH", TocCommand.ITEM_V2, ident) + item)]
        return []
