"""CRTP inside CPX over a serial line, as cflib's serial driver expects it, on a pty.

Frame: 0xFF, length, data, XOR of start, length and data; data = the 2-byte CPX header, then the
payload (for CRTP: the header byte and up to 30 bytes). The host blocks until the vehicle sends the
sync frame FF 00 and answers FF 00; from then on each side acknowledges every frame it receives
with FF 00 (clear to send). cflib only opens devices that pyserial lists, so the pty's slave is
reached through a symlink such as /dev/ttyUSB7.
"""

from __future__ import annotations

import os
import select
import threading
import time

from firmware_bridge.firmware import Firmware, run_clock
from protocols import crtp
from protocols.errors import ProtocolError

CPX_STM32, CPX_HOST = 1, 3
CPX_SYSTEM, CPX_CRTP = 1, 3
SYNC = b"\xff\x00"


def _xor(data: bytes) -> int:
    x = 0
    for b in data:
        x ^= b
    return x


def frame(payload: bytes) -> bytes:
    """A CPX-over-UART frame from the vehicle to the host carrying one CRTP packet."""
    data = bytes([0x40 | (CPX_STM32 << 3) | CPX_HOST, CPX_CRTP]) + payload
    head = bytes([0xFF, len(data)])
    return head + data + bytes([_xor(head + data)])


class FrameParser:
    """Bytes in, (function, payload) frames out; resynchronises on the next 0xFF after garbage.

    A frame that stops arriving half-way is given up after `stall_s` (a whole frame takes under
    5 ms at 576000 baud): a garbage 0xFF with a large length byte must not swallow what follows.
    """

    def __init__(self, stall_s: float = 0.02) -> None:
        self.buf = bytearray()
        self.synced = False  # the host's FF 00 seen
        self.bad = 0
        self.stall_s = stall_s
        self._waiting_since: float | None = None

    def feed(self, data: bytes, now: float | None = None) -> list[tuple[int, bytes]]:
        now = time.monotonic() if now is None else now
        out: list[tuple[int, bytes]] = []
        if not data and self._waiting_since is not None and now - self._waiting_since > self.stall_s:
            while self.buf:  # every byte here is old: a partial frame among them has stalled too
                del self.buf[:1]
                self.bad += 1
                out += self._frames()
            self._waiting_since = None
            return out
        self.buf += data
        out = self._frames()
        self._waiting_since = now if self.buf else None
        return out

    def _frames(self) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        while True:
            start = self.buf.find(0xFF)
            if start < 0:
                self.buf.clear()
                return out
            del self.buf[:start]
            if len(self.buf) < 2:
                return out
            size = self.buf[1]
            if size == 0:  # sync / clear to send
                self.synced = True
                del self.buf[:2]
                continue
            if len(self.buf) < size + 3:
                return out
            raw = bytes(self.buf[:size + 3])
            if _xor(raw[:-1]) != raw[-1] or size < 2:
                self.bad += 1
                del self.buf[:1]  # not a frame after all: look for the next start
                continue
            del self.buf[:size + 3]
            out.append((raw[3] & 0x3F, raw[4:-1]))


class SerialServer:
    """Serves one Firmware on a pty, reachable as `link_path` (a symlink to the pty's slave)."""

    def __init__(self, firmware: Firmware, link_path: str, clock: bool = True) -> None:
        if os.path.lexists(link_path):
            raise FileExistsError(f"{link_path} exists: choose a free device name")
        self.fw = firmware
        self.master, slave = os.openpty()
        self.slave_name = os.ttyname(slave)
        os.close(slave)
        os.symlink(self.slave_name, link_path)
        self.link_path = link_path
        self.parser = FrameParser()
        self._write_lock = threading.Lock()
        self._stop = threading.Event()
        # Without its own clock it is fed through `emit` by the transport that owns the clock.
        loops = (self._read, self._clock) if clock else (self._read,)
        self._threads = [threading.Thread(target=f, name=f"sitl-serial-{f.__name__}", daemon=True) for f in loops]

    @property
    def uri(self) -> str:
        return f"serial://{os.path.basename(self.link_path)}"

    def start(self) -> SerialServer:
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        try:
            os.unlink(self.link_path)
        except FileNotFoundError:
            pass
        os.close(self.master)

    def _write(self, data: bytes) -> None:
        with self._write_lock:
            try:
                os.write(self.master, data)
            except OSError:
                pass

    def _read(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.02)
            if not ready:
                if not self.parser.synced:
                    self._write(SYNC)  # until the host answers our sync
                self._handle(self.parser.feed(b""))  # let a stalled partial frame go
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:  # no reader on the slave side yet
                time.sleep(0.05)
                continue
            self._handle(self.parser.feed(data))

    def _handle(self, frames: list[tuple[int, bytes]]) -> None:
        for function, payload in frames:
            self._write(SYNC)  # clear to send the next frame
            if function != CPX_CRTP or not payload:
                continue  # CPX system functions (link bridge, client connected): nothing to answer
            try:
                port, channel, body = crtp.parse(payload)
            except ProtocolError:
                continue
            for reply in self.fw.handle(port, channel, body):
                self._write(frame(crtp.packet(*reply)))

    def emit(self, reply: tuple[int, int, bytes]) -> None:
        """Send one packet to the host (once it has answered the sync)."""
        if self.parser.synced:
            self._write(frame(crtp.packet(*reply)))

    def _clock(self) -> None:
        run_clock(self.fw, self._stop, [self.emit])
