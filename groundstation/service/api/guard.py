"""Who may knock at the station's one URL, checked before any route runs (Jupyter Server's rules):

- **Host**: a request naming a host the station is not (a page whose name was re-pointed at
  127.0.0.1, DNS rebinding) is answered 421 and reaches nothing.
- **Origin**: a WebSocket handshake, and every request that can change something, from a page of
  another site is refused with 403 (browsers let any page open a WebSocket anywhere, and send a
  "simple" POST without asking first). A request without Origin falls back to its Referer; one
  with neither is a script's, and the token (where one is set) is what guards it.
- **No simple POST**: a POST must say `Content-Type: application/json` or carry a header no form
  can set (`X-Requested-With`, `X-Lease-Id`, `Authorization`), so that another origin's browser
  would have to ask first (a CORS preflight, which the station never grants).

It is ASGI middleware rather than a FastAPI dependency because it must also stand in front of
the relayed viser WebSocket and of paths no router declares.
"""

from __future__ import annotations

import json
import socket
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
App = Callable[[Scope, Receive, Send], Awaitable[None]]

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "[::1]")
WILDCARDS = ("0.0.0.0", "::", "")
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
# Headers a page of another origin cannot send without a preflight, so a POST that carries one
# was not forged by a form or a `no-cors` fetch.
NOT_SIMPLE = (b"x-requested-with", b"x-lease-id", b"authorization")
UI_HEADER = "X-Requested-With"  # what the station's own clients send on a POST without a JSON body
UI_HEADER_VALUE = "beavis-gs"


def _bracketed(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


@dataclass(frozen=True)
class Doors:
    """The hosts (lower-case names, IPv6 in brackets, no port) and origins (`scheme://host:port`)
    this station answers to."""

    hosts: frozenset[str]
    origins: frozenset[str]

    @classmethod
    def of(cls, bind_host: str, port: int, tls: bool, allowed_hosts: Iterable[str] = (),
           allowed_origins: Iterable[str] = ()) -> Doors:
        """The station's own names: loopback's, the bound address, the machine's own names and
        addresses when it listens on all of them, and those the user added."""
        names = {*LOOPBACK_NAMES, *(_bracketed(h.lower()) for h in allowed_hosts)}
        if bind_host in WILDCARDS:
            names |= {_bracketed(n.lower()) for n in _own_names()}
        else:
            names.add(_bracketed(bind_host.lower()))
        scheme = "https" if tls else "http"
        origins = {f"{scheme}://{n}:{port}" for n in names}
        for o in allowed_origins:
            normal = origin_of(o)
            if normal is None:
                raise ValueError(f"--allow-origin {o!r} is not an origin (scheme://host[:port])")
            origins.add(normal)
        return cls(frozenset(names), frozenset(origins))


def _own_names() -> set[str]:
    """This machine's host name and the addresses it resolves to locally (no network asked)."""
    name = socket.gethostname()
    found = {name, socket.getfqdn(name)}
    try:
        found |= {str(info[4][0]) for info in socket.getaddrinfo(name, None)}
    except OSError:
        pass
    return found


def origin_of(url: str) -> str | None:
    """`scheme://host:port` of a URL, the port made explicit; None for an opaque or odd one ("null")."""
    try:
        parts = urlsplit(url.strip())
        port = parts.port
    except ValueError:
        return None
    if parts.scheme not in ("http", "https", "ws", "wss") or not parts.hostname:
        return None
    scheme = {"ws": "http", "wss": "https"}.get(parts.scheme, parts.scheme)
    port = port or (443 if scheme == "https" else 80)
    return f"{scheme}://{_bracketed(parts.hostname.lower())}:{port}"


def host_name(host_header: str) -> str:
    """The name of a Host header, without its port (IPv6 kept in brackets)."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[: h.find("]") + 1] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


class Guard:
    """The checks above, around the whole application."""

    def __init__(self, app: App, doors: Doors) -> None:
        self.app = app
        self.doors = doors

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            refusal = self.refusal(scope)
            if refusal is not None:
                await _refuse(scope, send, *refusal)
                return
        await self.app(scope, receive, send)

    def refusal(self, scope: Scope) -> tuple[int, str] | None:
        """(HTTP status, why) for a request that must not reach the station, else None."""
        headers: dict[bytes, bytes] = dict(scope.get("headers") or [])
        host = headers.get(b"host")
        if host is not None and host_name(host.decode("latin-1")) not in self.doors.hosts:
            return 421, (f"this station does not answer to the host {host.decode('latin-1')!r} (start it with "
                         "--allowed-host NAME to add a name)")
        websocket = scope["type"] == "websocket"
        method = scope.get("method", "GET")
        if not websocket and method in SAFE_METHODS:
            return None
        origin = headers.get(b"origin") or headers.get(b"referer")
        if origin is not None and origin_of(origin.decode("latin-1")) not in self.doors.origins:
            return 403, (f"refused a request from the page {origin.decode('latin-1')!r}: only the station's own "
                         "pages may connect or change anything (start it with --allow-origin URL to add one)")
        if method == "POST" and not _json(headers) and not any(h in headers for h in NOT_SIMPLE):
            return 415, ("a POST needs Content-Type: application/json (or an X-Requested-With header): another "
                         "site's page could send this one without asking")
        return None


def _json(headers: dict[bytes, bytes]) -> bool:
    media = headers.get(b"content-type", b"").split(b";", 1)[0].strip().lower()
    return media == b"application/json" or (media.startswith(b"application/") and media.endswith(b"+json"))


async def _refuse(scope: Scope, send: Send, status: int, why: str) -> None:
    """The refusal as JSON `{"detail"}`; a WebSocket handshake gets it as the HTTP answer where the
    server can send one (uvicorn can), else closed before it was accepted (a 403)."""
    body = json.dumps({"detail": why}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if scope["type"] == "websocket":
        if "websocket.http.response" not in scope.get("extensions", {}):
            await send({"type": "websocket.close", "code": 1008, "reason": why[:120]})
            return
        await send({"type": "websocket.http.response.start", "status": status, "headers": headers})
        await send({"type": "websocket.http.response.body", "body": body})
        return
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
