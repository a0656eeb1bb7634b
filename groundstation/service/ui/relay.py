"""One URL: the API serves viser's page at `/` and relays its WebSocket to the viser server, which
listens on loopback only (viser has no ASGI app of its own; STACK-NOTES). The bearer token guards
both: a browser brings it once as `?token=` and keeps it as a same-site cookie, since a page's
WebSocket can carry no header and viser's client drops the query from its socket's URL.

viser's own port is no second door: it answers only a request carrying the per-start secret that
this relay alone presents (`RELAY_HEADER`), so a local user or process that finds the port gets a
403, never the panel (whose controls hold the station's token and a pilot lease)."""

from __future__ import annotations

import asyncio
import secrets
import threading
import warnings
from collections.abc import Callable, Mapping
from http import HTTPStatus
from pathlib import Path
from typing import Annotated, Any, TypeVar

import viser
import websockets
import websockets.asyncio.server
from fastapi import APIRouter, Cookie, HTTPException, Query, Request, WebSocket
from fastapi.responses import HTMLResponse
from viser._messages import Message as ViserMessage  # (private: viser pinned <1.2; the fuzz test fails if it moves)
from websockets.asyncio.client import ClientConnection
from websockets.asyncio.server import ServerConnection
from websockets.http11 import Request as WsRequest

import web
from groundstation.service.api.deps import BROWSER_COOKIE, authorized
from groundstation.service.api.station import Station

PAGE = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"  # the whole client, inlined
OVERLAY = Path(web.__file__).resolve().parent / "overlay.html"  # the emergency stop and the status bar
MAX_MESSAGE_BYTES = 50 * 1024 * 1024  # viser's own limit
MAX_UP_BYTES = 4 * 1024 * 1024  # what a page sends: GUI values, clicks, a mission file's upload in parts
RELAY_HEADER = "X-Beavis-Relay"  # the per-start secret viser's server asks of every request
T = TypeVar("T")
_PATCHING = threading.Lock()

page = APIRouter(include_in_schema=False)


def _allowed(station: Station, token: str | None) -> bool:
    return authorized(station, f"Bearer {token}" if token else None)


@page.get("/")
def index(request: Request, token: Annotated[str | None, Query()] = None,
          beavis_token: Annotated[str | None, Cookie()] = None) -> HTMLResponse:
    station: Station = request.app.state.station
    given = token or beavis_token
    if not _allowed(station, given):
        raise HTTPException(401, "missing or wrong token: open this page as /?token=TOKEN")
    response = HTMLResponse(_page())
    if token and station.settings.token is not None:
        response.set_cookie(BROWSER_COOKIE, token, httponly=True, samesite="strict",
                            secure=station.settings.access.tls)  # (over TLS, never sent in clear)
    return response


def _page() -> str:
    html = PAGE.read_text()
    at = html.rfind("</body>")
    return html[:at] + OVERLAY.read_text() + html[at:] if at >= 0 else html + OVERLAY.read_text()


@page.websocket("/")
async def relay(ws: WebSocket) -> None:
    station: Station = ws.app.state.station
    if not _allowed(station, ws.cookies.get(BROWSER_COOKIE)):
        await ws.close(code=4401, reason="missing or wrong token")
        return
    port = ws.app.state.viser_port
    offered = [p.strip() for p in ws.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
    protocol = next((p for p in offered if p.startswith("viser-v")), None)
    if port is None or protocol is None:
        await ws.close(code=4404, reason="no 3D view here")
        return
    await ws.accept(subprotocol=protocol)
    async with websockets.connect(f"ws://127.0.0.1:{port}/", subprotocols=[websockets.Subprotocol(protocol)],
                                  additional_headers={RELAY_HEADER: ws.app.state.viser_secret},
                                  max_size=MAX_MESSAGE_BYTES, compression=None) as upstream:
        await _pump(ws, upstream)


def behind_relay(start: Callable[[], T]) -> tuple[T, str]:
    """`start()` (which starts a viser server) with that server answering only requests that carry
    a new secret, and the secret. viser offers no hook for a check of its own, so the websockets
    `serve` it calls is wrapped while it starts, adding the check to viser's own request handler;
    tests/service/test_security.py tries the port and fails if a viser upgrade bypasses it."""
    secret = secrets.token_urlsafe(32)
    original = websockets.asyncio.server.serve

    def serve(*args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        def check(connection: ServerConnection, request: WsRequest) -> Any:
            if not secrets.compare_digest(request.headers.get(RELAY_HEADER, ""), secret):
                return connection.respond(HTTPStatus.FORBIDDEN, "beavis-gs: this port is the station's own; "
                                          "open the station's URL instead\n")
            return process_request(connection, request) if process_request is not None else None

        return original(*args, process_request=check, **kwargs)

    with _PATCHING:
        websockets.asyncio.server.serve = serve  # type: ignore[assignment,misc]
        try:
            made = start()
        finally:
            websockets.asyncio.server.serve = original  # type: ignore[misc]
    return made, secret


def _not_viser(message: Mapping[str, Any]) -> tuple[int, str] | None:
    """(close code, why) for a frame viser's client never sends: the page that sent it is not one
    (a bad or hostile client), and it is closed before the frame reaches viser's server."""
    data = message.get("bytes")
    if data is None:
        return 1003, "viser's protocol is binary frames only"
    if len(data) > MAX_UP_BYTES:
        return 1009, f"a frame over {MAX_UP_BYTES} bytes"
    try:  # viser's own reading of a message (its server would fail on it the same way, out of our sight)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (viser warns of a field of the wrong type, then goes on)
            ViserMessage.deserialize(data)
    except Exception as exc:  # noqa: BLE001 - whatever viser's reader raises: not a message of viser's
        return 1007, f"not a viser message ({type(exc).__name__})"
    return None


async def _pump(ws: WebSocket, upstream: ClientConnection) -> None:
    """Both directions until either side closes."""

    async def down() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await ws.send_bytes(message)
            else:
                await ws.send_text(message)

    async def up() -> None:
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
            refusal = _not_viser(message)
            if refusal is not None:
                await ws.close(code=refusal[0], reason=refusal[1])
                return
            await upstream.send(message["bytes"])

    tasks = [asyncio.ensure_future(down()), asyncio.ensure_future(up())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
