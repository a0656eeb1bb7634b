"""CRTP over UDP as cflib's udp driver expects it: one datagram is one CRTP packet (header byte and
up to 30 payload bytes), no checksum, no handshake; a lone 0xFF (the scan probe) is answered.

The firmware is clocked here in real time (100 Hz); impairments (loss, latency) apply both ways.
With `radio_share`, the link is one of several on a Crazyradio they share: it has that share of
the radio's 250 kbps (a radio serving its links in turn gives each an equal share). A packet
to the station waits for its turn on the air, the backlog at most a quarter second (the
firmware's transmit queue, which holds a thermal frame's chunks while the radio catches up); a
packet from the station takes its air time too. Past the backlog either is lost, as on a
saturated radio.
"""

from __future__ import annotations

import heapq
import random
import socket
import threading
import time

from firmware_bridge.firmware import Firmware, run_clock
from protocols import crtp
from protocols.errors import ProtocolError

BACKLOG_S = 0.25  # of air time a link's packets may wait for: one thermal frame's period at 4 Hz


class RadioShare:
    """A link's share of a radio's air time: each packet's turn on the air, after those before it."""

    def __init__(self, share: float) -> None:
        if not 0.0 < share <= 1.0:
            raise ValueError(f"a radio share is in (0, 1], got {share}")
        self.rate_bps = share * crtp.RADIO_BPS
        self._free = time.monotonic()  # when the air is this link's again
        self._lock = threading.Lock()
        self.over = 0  # packets lost to a full backlog

    def turn(self, size: int) -> float | None:
        """When a packet of `size` bytes is through (monotonic s), or None: the backlog is full, lost."""
        with self._lock:
            now = time.monotonic()
            start = max(now, self._free)
            if start - now > BACKLOG_S:
                self.over += 1
                return None
            self._free = start + 8 * (size + crtp.ESB_OVERHEAD_BYTES) / self.rate_bps
            return self._free


class UdpServer:
    """Serves one Firmware to the last client that spoke to it, on 127.0.0.1 by default."""

    def __init__(self, firmware: Firmware, host: str = "127.0.0.1", port: int = 19850,
                 loss: float = 0.0, latency_ms: float = 0.0, seed: int = 0, radio_share: float | None = None) -> None:
        if not 0.0 <= loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {loss}")
        if latency_ms < 0:
            raise ValueError(f"latency must not be negative, got {latency_ms} ms")
        self.fw = firmware
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)  # ride out bursts
        self.sock.bind((host, port))
        self.sock.settimeout(0.1)
        self.host, self.port = self.sock.getsockname()
        self.loss = loss
        self.latency_s = latency_ms / 1000.0
        self.client: tuple[str, int] | None = None
        self._cut_until = 0.0
        self.corrupt = 0.0
        self.received = self.sent = self.dropped = self.malformed = 0
        self.radio = None if radio_share is None else RadioShare(radio_share)
        self.last_rx = time.monotonic()  # (the last datagram's arrival; from the start until one comes)
        self._rng = random.Random(seed)
        self._queue: list[tuple[float, int, bytes]] = []
        self._seq = 0
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self.outputs = [lambda reply: self._out(*reply)]  # more transports may hang on this clock
        self._threads = [threading.Thread(target=f, name=f"sitl-{f.__name__}", daemon=True)
                         for f in (self._receive, self._clock, self._send)]

    def set_loss(self, loss: float) -> None:
        if not 0.0 <= loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {loss}")
        self.loss = loss

    def set_latency_ms(self, latency_ms: float) -> None:
        if latency_ms < 0:
            raise ValueError(f"latency must not be negative, got {latency_ms} ms")
        self.latency_s = latency_ms / 1000.0

    def set_corrupt(self, p: float) -> None:
        """Flip a random byte in this share of datagrams, both ways."""
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"corruption must be in [0, 1], got {p}")
        self.corrupt = p

    def _mangle(self, data: bytes) -> bytes:
        if self.corrupt and data and self._rng.random() < self.corrupt:
            b = bytearray(data)
            b[self._rng.randrange(len(b))] ^= 1 << self._rng.randrange(8)
            return bytes(b)
        return data

    def cut(self, seconds: float) -> None:
        """Drop everything, both ways, for `seconds` from now."""
        if seconds < 0:
            raise ValueError(f"a cut lasts a positive time, got {seconds} s")
        self._cut_until = time.monotonic() + seconds

    def _lost(self) -> bool:
        return time.monotonic() < self._cut_until or self._rng.random() < self.loss

    @property
    def uri(self) -> str:
        return f"udp://{self.host}:{self.port}"

    def start(self) -> UdpServer:
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        for t in self._threads:
            t.join(timeout=2.0)
        self.sock.close()

    def _out(self, port: int, channel: int, payload: bytes) -> None:
        aired = time.monotonic() if self.radio is None else self.radio.turn(1 + len(payload))
        if self.client is None or self._lost() or aired is None:
            self.dropped += self.client is not None
            return
        with self._cv:
            self._seq += 1
            heapq.heappush(
                self._queue, (aired + self.latency_s, self._seq, self._mangle(crtp.packet(port, channel, payload))))
            self._cv.notify()

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(64)
            except TimeoutError:
                continue
            except OSError:
                return
            self.received += 1
            self.last_rx = time.monotonic()
            if self._lost() or (self.radio is not None and self.radio.turn(len(data)) is None):
                self.dropped += 1
                continue
            self.client = addr
            data = self._mangle(data)
            if len(data) == 1 and crtp.is_null(data[0]):
                self._out(crtp.Port.LINK, 3, b"")  # the scan probe: any answer will do
                continue
            try:
                port, channel, payload = crtp.parse(data)
            except ProtocolError:
                self.malformed += 1
                continue
            for reply in self.fw.handle(port, channel, payload):
                self._out(*reply)

    def _clock(self) -> None:
        run_clock(self.fw, self._stop, self.outputs)

    def _send(self) -> None:
        while not self._stop.is_set():
            with self._cv:
                while not self._queue and not self._stop.is_set():
                    self._cv.wait(0.1)
                if self._stop.is_set():
                    return
                due, _, data = self._queue[0]
                wait = due - time.monotonic()
                if wait > 0:
                    self._cv.wait(wait)
                    continue
                heapq.heappop(self._queue)
            client = self.client
            if client is None:
                continue
            try:
                self.sock.sendto(data, client)
                self.sent += 1
            except OSError:
                pass
