"""Garbage for the station's WebSockets (the UI's at `/`, the stream's at `/api/v1/ws`): random
bytes and text, truncated msgpack, msgpack of the wrong shape, now and then an oversized frame;
bad clients one after another, each sending until it is closed. `bench loop --fuzz` measures
what it costs the loop, and tests/service/test_security.py what it does to everything else."""

from __future__ import annotations

import random
import threading
import time

import msgspec
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.typing import Subprotocol

VISER = Subprotocol("viser-v1.1.1")  # (the relay takes any viser-v*)
KINDS = {"/api/v1/ws": ("bytes", "text"), "/": ("bytes", "text", "truncated", "shape")}
OVERSIZED_BYTES = 20 * 1024 * 1024
CLOSE_WITHIN_S = 5.0  # a bad client not closed by then counts as not closed
_SHAPES: list[object] = [[1, 2, 3], 42, None, {"type": 7}, {"no": "type"}, {"type": "GuiUpdateMessage"},
                         {"type": "NoSuchMessage", "x": [1] * 50}, {"type": "ViewerCameraMessage", "wxyz": "up"}]


def garbage(rng: random.Random, kind: str) -> bytes | str:
    """One bad frame of `kind` (one of KINDS' values)."""
    if kind == "bytes":
        return rng.randbytes(rng.randint(1, 512))
    if kind == "text":
        return "".join(chr(rng.randint(1, 0x2FF)) for _ in range(rng.randint(1, 64)))
    if kind == "truncated":
        whole = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "id": "x" * 40, "updates": {"value": 1.0}})
        return whole[: rng.randint(1, len(whole) - 1)]
    return msgspec.msgpack.encode(rng.choice(_SHAPES))  # msgpack of the wrong shape


def fuzz(ws_url: str, frames: int, seed: int = 22, stop: threading.Event | None = None) -> dict[str, int]:
    """Up to `frames` bad frames at `ws_url` (ws://host:port) from bad clients one after another
    (until `stop`); how many were sent and how many clients the station closed."""
    rng = random.Random(seed)
    sent = closed = clients = 0
    while sent < frames and not (stop is not None and stop.is_set()):
        path = rng.choice(list(KINDS))
        clients += 1
        bad = connect(ws_url + path, subprotocols=[VISER] if path == "/" else None, open_timeout=30, max_size=None)
        try:
            for _ in range(rng.randint(1, 400)):
                bad.send(garbage(rng, rng.choice(KINDS[path])))
                sent += 1
            if rng.random() < 0.05:
                bad.send(b"\0" * OVERSIZED_BYTES)
                sent += 1
            deadline = time.monotonic() + CLOSE_WITHIN_S
            while (left := deadline - time.monotonic()) > 0:  # what the station sent first, then its close
                bad.recv(timeout=left)
        except ConnectionClosed:
            closed += 1
        except TimeoutError:
            pass
        finally:
            bad.close()
    return {"frames_sent": sent, "clients": clients, "clients_closed": closed}
