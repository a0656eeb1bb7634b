"""The memory port: the emulated vehicle has no memories (no EEPROM, no decks), and says so."""

from __future__ import annotations

from firmware_bridge.ports import Reply
from protocols.crtp import MemChannel, MemCommand, Port


class MemPort:
    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        if channel == MemChannel.INFO and payload[:1] == bytes([MemCommand.NBR]):
            return [(Port.MEM, MemChannel.INFO, bytes([MemCommand.NBR, 0]))]
        return []
