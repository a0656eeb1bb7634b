"""The platform port: the CRTP protocol version cflib asks for, and the app channel the BEAVIS app
speaks on (handed to the vehicle)."""

from __future__ import annotations

from collections.abc import Callable

from firmware_bridge.ports import Reply
from protocols.crtp import PlatformChannel, Port, VersionCommand


class PlatformPort:
    def __init__(self, protocol_version: int, app: Callable[[bytes], list[Reply]]) -> None:
        self.protocol_version = protocol_version
        self.app = app

    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        if channel == PlatformChannel.VERSION and payload[:1] == bytes([VersionCommand.GET_PROTOCOL]):
            return [
                (Port.PLATFORM, PlatformChannel.VERSION, bytes([VersionCommand.GET_PROTOCOL, self.protocol_version]))
            ]
        if channel == PlatformChannel.APP:
            return self.app(payload)
        return []
