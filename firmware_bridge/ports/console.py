"""The console port: the firmware's text output, sent in packets of at most 30 bytes."""

from __future__ import annotations

from firmware_bridge.ports import Reply
from protocols.crtp import MAX_PAYLOAD, Port


class ConsolePort:
    def __init__(self) -> None:
        self.pending: list[bytes] = []

    def say(self, text: bytes) -> None:
        self.pending.append(text)

    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        return []  # the host sends nothing here

    def drain(self) -> list[Reply]:
        out = [(int(Port.CONSOLE), 0, line[:MAX_PAYLOAD]) for line in self.pending]
        self.pending.clear()
        return out
