"""The topic stream (groundstation/service/api/routers/stream.py) as its ASGI messages, without a
server: an event published the instant the handshake goes out is in the stream."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import MutableMapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from starlette.websockets import WebSocket

from groundstation.core.config import ServeSettings, SessionConfig
from groundstation.service.api.routers.stream import stream
from groundstation.service.api.station import Fleet, Station
from protocols.messages import SessionEvent
from protocols.states import EventKind, SessionState, Severity


def _event(reason: str) -> SessionEvent:
    return SessionEvent(t_ns=time.monotonic_ns(), from_state=SessionState.HOLDING, to_state=SessionState.HOLDING,
                        reason=reason, by="station", kind=EventKind.STATION, severity=Severity.WARNING)


def test_an_event_published_as_the_handshake_goes_out_is_streamed(tmp_path: Path) -> None:
    """A client that opens the stream and at once causes an event (kills the flight process) must
    hear of it: the subscription is there before the client can see the stream open."""
    station = Station(ServeSettings(session=SessionConfig(), data_dir=tmp_path))
    sent: list[MutableMapping[str, Any]] = []

    async def run() -> None:
        inbox: asyncio.Queue[MutableMapping[str, Any]] = asyncio.Queue()
        await inbox.put({"type": "websocket.connect"})

        async def send(message: MutableMapping[str, Any]) -> None:
            sent.append(message)
            if message["type"] == "websocket.accept":  # the client sees the stream open, and acts
                station.bus.publish(_event("the flight process died"))
            elif message["type"] == "websocket.send":
                await inbox.put({"type": "websocket.disconnect", "code": 1000})

        scope = {"type": "websocket", "path": "/api/v1/ws", "headers": [], "query_string": b"",
                 "app": SimpleNamespace(state=SimpleNamespace(fleet=Fleet([station])))}
        ws = WebSocket(scope, inbox.get, send)
        await asyncio.wait_for(stream(ws, topics="/session/event"), timeout=5.0)

    asyncio.run(run())
    frames = [json.loads(m["text"]) for m in sent if m["type"] == "websocket.send"]
    assert [f["data"]["reason"] for f in frames if f["topic"] == "/session/event"] == ["the flight process died"]
