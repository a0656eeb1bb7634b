"""The console port: the firmware's text output, sent in packets of at most 30 bytes."""

from __future__ import annotations

from firmware_bridge.ports import Reply
from protocols.crtp import MAX_PAYLOAD, Port


class ConsolePort:
    def __init__(self) -> None:
        self.pending: list[bytes] = []

    def say(self, text: bytes) -> None:
        if text:
            self.pending.append(text)

    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        return []  # the host sends nothing here

    def drain(self) -> list[Reply]:
        text = b"".join(self.pending)  # (cut into packets as the firmware's console cuts its buffer)
        out = [(int(Port.CONSOLE), 0, text[i:i + MAX_PAYLOAD]) for i in range(0, len(text), MAX_PAYLOAD)]
        self.pending.clear()
        return out
