"""The emulated firmware's CRTP ports: one handler per port, as cflib splits the Crazyflie into
subsystems (`cf.log`, `cf.param`, `cf.mem`, ...), behind a router that only picks the handler.

A handler answers one incoming packet with the replies it sends back; it never sees bytes of
another port and never touches the transport.
"""

from __future__ import annotations

from typing import Protocol

Reply = tuple[int, int, bytes]  # port, channel, payload


class PortHandler(Protocol):
    def handle(self, channel: int, payload: bytes) -> list[Reply]: ...


class Router:
    """Hands each packet to its port's handler; a port nobody serves gets no answer."""

    def __init__(self, handlers: dict[int, PortHandler]) -> None:
        self.handlers = handlers

    def handle(self, port: int, channel: int, payload: bytes) -> list[Reply]:
        handler = self.handlers.get(port)
        return [] if handler is None else handler.handle(channel, payload)
