"""The front camera's link: the AI-deck's Wi-Fi image stream (CPX over TCP, protocols/cpx.py) read
on a thread of its own, each whole frame published as `FrontFrame`, and the stream's health as
`CameraStats` once a second.

A bad magic, a truncated frame, an oversized size or a frame that does not decode is dropped and
counted; a stream that loses its framing, goes silent or closes is dropped, counted and connected
again, with a growing pause between attempts. Nothing here raises into the session: the camera is
a payload, and a flight goes on without it.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections import Counter
from typing import Literal

from groundstation.core.bus import Bus
from groundstation.core.config import camera_uri
from groundstation.core.front_image import pixels
from protocols import cpx
from protocols.errors import ProtocolError
from protocols.messages import CameraStats, FrontFrame

SILENCE_S = 2.0  # a stream with nothing for this long is dropped and connected again
BACKOFF_S = (0.25, 2.0)  # the pause before connecting again: from, doubling up to
STATS_PERIOD_S = 1.0
COUNTED = ("bad_magic", "truncated", "oversized")


class CameraLink:
    """One deck's stream, from `start` until `stop`."""

    def __init__(self, bus: Bus, uri: str) -> None:
        self.bus = bus
        self.uri = uri
        self.host, self.port = camera_uri(uri)
        self.connected = False
        self.frames = 0
        self.undecodable = 0
        self.connections_lost = 0
        self.last_error = ""
        self._dropped_before: Counter[str] = Counter()  # what earlier connections dropped
        self._assembler = cpx.FrameAssembler()
        self._counting = threading.Lock()  # (the stats thread reads the counters the stream's thread writes)
        self._window: list[tuple[float, int]] = []  # (arrival, bytes) over the last second
        self._stop = threading.Event()
        self._sock: socket.socket | None = None
        self._threads = [threading.Thread(target=self._run, name="camera-link", daemon=True),
                         threading.Thread(target=self._report, name="camera-stats", daemon=True)]

    def start(self) -> CameraLink:
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        sock = self._sock
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
        for t in self._threads:
            t.join(timeout=5.0)

    # --- the stream ---------------------------------------------------------------------------
    def _run(self) -> None:
        pause = BACKOFF_S[0]
        while not self._stop.is_set():
            try:
                sock = socket.create_connection((self.host, self.port), timeout=SILENCE_S)
            except OSError as exc:
                self.last_error = f"cannot reach the camera at {self.uri}: {exc}"
                self._stop.wait(pause)
                pause = min(2 * pause, BACKOFF_S[1])
                continue
            pause = BACKOFF_S[0]
            self._sock = sock
            self.connected = True
            try:
                self._read(sock)
            finally:
                self.connected = False
                self._sock = None
                sock.close()
            if not self._stop.is_set():
                self.connections_lost += 1
                self._stop.wait(pause)

    def _read(self, sock: socket.socket) -> None:
        """Frames until the stream breaks (its reason kept in last_error) or `stop`."""
        stream, assembler = cpx.PacketStream(), cpx.FrameAssembler()
        with self._counting:
            self._dropped_before += self._assembler.dropped
            self._assembler = assembler
        sock.settimeout(SILENCE_S)
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
            except TimeoutError:
                self.last_error = f"the camera sent nothing for {SILENCE_S:g} s"
                return
            except OSError as exc:
                self.last_error = f"the camera's stream broke: {exc}"
                return
            if not data:
                self.last_error = "the camera closed the stream"
                return
            try:
                packets = stream.feed(data)
            except ProtocolError:
                packets = []
            for packet in packets:
                with self._counting:
                    before = assembler.dropped.total()
                    image = assembler.add(packet)
                if assembler.dropped.total() != before:
                    self.last_error = assembler.last_error
                if image is not None:
                    self._frame(image)
            if stream.broken is not None:
                self.last_error = f"the camera's stream lost its framing: {stream.broken}"
                return

    def _frame(self, image: cpx.Image) -> None:
        h = image.header
        fmt: Literal["jpeg", "raw"] = "jpeg" if h.format == cpx.Format.JPEG else "raw"
        if h.depth != 1 or pixels(fmt, h.width, h.height, image.data) is None:
            self.undecodable += 1
            self.last_error = f"a {fmt} frame that does not decode to {h.width}x{h.height} greyscale"
            return
        self.frames += 1
        now = time.monotonic()
        self._window = [(t, n) for t, n in self._window if t > now - 1.0] + [(now, len(image.data))]
        self.bus.publish(FrontFrame(t_ns=time.monotonic_ns(), frame_id=self.frames, width=h.width, height=h.height,
                                    format=fmt, data=image.data))

    # --- its health ---------------------------------------------------------------------------
    def stats(self) -> CameraStats:
        with self._counting:
            dropped = self._dropped_before + self._assembler.dropped
        now = time.monotonic()
        window = [(t, n) for t, n in self._window if t > now - 1.0]
        counted = {k: dropped.get(k, 0) for k in COUNTED}
        other = sum(v for k, v in dropped.items() if k not in COUNTED)
        return CameraStats(t_ns=time.monotonic_ns(), uri=self.uri, connected=self.connected, frames=self.frames,
                           fps=float(len(window)), rate_bps=8.0 * sum(n for _, n in window),
                           dropped=sum(dropped.values()) + self.undecodable, undecodable=self.undecodable,
                           other=other, connections_lost=self.connections_lost, last_error=self.last_error,
                           **counted)

    def _report(self) -> None:
        while not self._stop.wait(STATS_PERIOD_S):
            self.bus.publish(self.stats())
