"""The topic stream: a WebSocket that sends `{"topic", "data"}` messages of the topics a client
asks for, each at most at the rate it asks (the newest value), session and link events whole
and at once. A late joiner gets the last value of each topic straight away."""

from __future__ import annotations

import asyncio
import math
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from groundstation.service.api.deps import station_of, ws_authorized
from groundstation.service.api.lease import LeaseRefused
from groundstation.service.api.station import Station, UnknownVehicle
from protocols.messages import TOPICS, LinkEvent, SessionEvent, as_json, to_jsonable

routes = APIRouter()
EVENTS = (SessionEvent, LinkEvent)  # delivered whole, never decimated


def _refusal(topics: str, rate_hz: float) -> str | None:
    wanted = {t for t in topics.split(",") if t}
    unknown = wanted - set(TOPICS)
    if unknown:
        return f"unknown topics {sorted(unknown)}"
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 100.0):
        return "rate_hz must be within 1..100"
    return None


@routes.websocket("/ws")
async def stream(ws: WebSocket, topics: str = "", rate_hz: float = 10.0, token: str | None = None,
                 lease_id: str | None = None) -> None:
    """Messages {"topic", "vehicle", "data"} of the topics asked for (comma-separated; empty: all but the front
    camera's frames, /camera/front/frame, whose JPEG comes base64-encoded to whoever names it:
    `AS_JSON`), each at
    most rate_hz (1..100); session and link events arrive whole and at once. With `lease_id` (the
    pilot lease the client holds) the lease lives as long as this connection: its close, or its
    silence past the pings, frees it and starts the pilot-lost action, as a page's does. The stream
    takes nothing from its clients: one that sends a frame is closed (1003)."""
    if not ws_authorized(ws, token):
        await ws.close(code=4401, reason="missing or wrong bearer token")
        return
    try:
        station = station_of(ws)
    except UnknownVehicle as exc:
        await ws.close(code=4404, reason=exc.reason)
        return
    refused = _refusal(topics, rate_hz)
    if lease_id is not None and not _holds(station, lease_id):
        refused = "lease_id is not the current pilot lease"
    if refused:
        await ws.close(code=4422, reason=refused)
        return
    loop, wake = asyncio.get_running_loop(), asyncio.Event()

    def wake_up() -> None:  # (in the publisher's thread)
        loop.call_soon_threadsafe(wake.set)

    wanted = {t for t in topics.split(",") if t} or {t for t, cls in TOPICS.items() if as_json(cls)}
    # Subscribed before the handshake completes: an event published the moment the client sees
    # the stream open (a crash it has just caused) is in the stream, never between the two.
    sub = station.bus.subscribe_latest([TOPICS[t] for t in wanted], whole=EVENTS, wake=wake_up)
    incoming: asyncio.Future[Any] | None = None
    try:
        await ws.accept()
        # Listen as well as talk: a client that leaves while nothing is due must still end this task.
        incoming = asyncio.ensure_future(ws.receive())
        while True:
            woken = asyncio.ensure_future(wake.wait())
            done, _ = await asyncio.wait({incoming, woken}, timeout=1.0 / rate_hz, return_when=asyncio.FIRST_COMPLETED)
            woken.cancel()
            if incoming in done:
                if incoming.result()["type"] != "websocket.disconnect":  # (the stream takes nothing from clients)
                    await ws.close(code=1003, reason="this stream takes no messages from its clients")
                return
            wake.clear()
            for t, m in sub.take():
                await ws.send_json({"topic": t, "vehicle": station.vehicle.id, "data": to_jsonable(m)})
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        if incoming is not None:
            incoming.cancel()
        station.bus.unsubscribe(sub)
        if lease_id is not None:
            await asyncio.to_thread(station.pilot_gone, lease_id, "closed its stream or stopped answering")


def _holds(station: Station, lease_id: str) -> bool:
    try:
        station.lease.check(lease_id)
    except LeaseRefused:
        return False
    return True
