"""The link port: echo (cflib's link test), the source string a scan reads, the sink."""

from __future__ import annotations

from collections.abc import Callable

from firmware_bridge.ports import Reply
from protocols.crtp import LinkChannel, Port


class LinkPort:
    def __init__(self, on_first_source: Callable[[], None]) -> None:
        self._on_first_source = on_first_source  # the boot banner, for the first client to connect
        self._greeted = False

    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        if channel == LinkChannel.SOURCE:
            if not self._greeted:
                self._greeted = True
                self._on_first_source()
            return [(Port.LINK, LinkChannel.SOURCE, b"Bitcraze Crazyflie")]
        if channel == LinkChannel.ECHO:
            return [(Port.LINK, LinkChannel.ECHO, payload)]
        return []  # sink, null
