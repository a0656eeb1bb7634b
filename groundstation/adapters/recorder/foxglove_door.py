"""The Foxglove port's door for older clients: foxglove-sdk 0.30's server accepts only the
subprotocol `foxglove.sdk.v1`, while Lichtblick and every client built on `@foxglove/ws-protocol`
offer only the protocol's older name, `foxglove.websocket.v1` (the same messages), and get 400.

It listens on the port the user asked for and hands each connection to the SDK's server (on a
loopback port of its own), renaming the subprotocol in the two handshake headers and nothing
else; after the handshake it moves bytes. foxglove-sdk has no option for the older name, so the
rename is ours."""

from __future__ import annotations

import asyncio
import contextlib
import re
import threading

NEW = b"foxglove.sdk.v1"
OLD = b"foxglove.websocket.v1"
HEAD_LIMIT = 16 * 1024  # a handshake's headers; longer is no client of ours
_PROTOCOL = re.compile(rb"^(sec-websocket-protocol:[ \t]*)(.*?)\r$", re.IGNORECASE | re.MULTILINE)


def rename(head: bytes, frm: bytes, to: bytes) -> tuple[bytes, bool]:
    """`head` with `frm` offered (or chosen) as `to` in its Sec-WebSocket-Protocol header, unless
    `to` is offered already; whether it renamed."""
    m = _PROTOCOL.search(head)
    if m is None:
        return head, False
    offered = [p.strip() for p in m.group(2).split(b",")]
    if frm not in offered or to in offered:
        return head, False
    value = b", ".join(to if p == frm else p for p in offered)
    return head[: m.start(2)] + value + head[m.end(2):], True


async def _pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    with contextlib.suppress(ConnectionError, asyncio.CancelledError):
        while data := await reader.read(1 << 16):
            writer.write(data)
            await writer.drain()
    with contextlib.suppress(ConnectionError, RuntimeError):
        writer.close()


class LegacyDoor:
    """`host`:`port` (0: a free one) in front of the SDK's server at 127.0.0.1:`inner_port`."""

    def __init__(self, host: str, port: int, inner_port: int) -> None:
        self.inner_port = inner_port
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._error: OSError | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port), name="foxglove-door", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(
                asyncio.start_server(self._handle, host, port, limit=HEAD_LIMIT))
        except OSError as exc:
            self._error = exc
            self._ready.set()
            return
        self.port = int(self._server.sockets[0].getsockname()[1])
        self._ready.set()
        self._loop.run_forever()

    async def _handle(self, client_r: asyncio.StreamReader, client_w: asyncio.StreamWriter) -> None:
        try:
            head, renamed = rename(await client_r.readuntil(b"\r\n\r\n"), OLD, NEW)
            server_r, server_w = await asyncio.open_connection("127.0.0.1", self.inner_port, limit=HEAD_LIMIT)
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, OSError):
            client_w.close()
            return
        server_w.write(head)
        try:
            answer = await server_r.readuntil(b"\r\n\r\n")
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, OSError):
            client_w.close()
            server_w.close()
            return
        client_w.write(rename(answer, NEW, OLD)[0] if renamed else answer)
        await asyncio.gather(_pipe(client_r, server_w), _pipe(server_r, client_w))

    def close(self) -> None:
        if self._error is None:
            self._loop.call_soon_threadsafe(self._server.close)
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5.0)
