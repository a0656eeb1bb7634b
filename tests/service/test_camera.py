"""The AI-deck's front camera over real TCP on loopback: `sitl --camera-port` read as Bitcraze's
stock viewer reads it, and the station's camera link surviving a hostile deck (garbage, truncated,
oversized and undecodable frames, a dropped connection), counting each and reconnecting by itself."""

from __future__ import annotations

import socket
import struct
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import cv2
import numpy as np

from groundstation.adapters.link.camera import CameraLink
from groundstation.core.bus import Bus
from protocols import cpx
from protocols.messages import FrontFrame
from tests.stations import sitl
from tests.waiting import eventually


def _rx(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        got = sock.recv(n - len(data))
        assert got, "the deck closed the stream"
        data += got
    return data


def _stock_viewer_frame(sock: socket.socket) -> tuple[tuple[int, ...], np.ndarray]:
    """One frame read as the stock opencv-viewer.py reads it: a 4-byte `<HBB`, the rest of the
    packet unpacked as `<BHHBBI`, then packets until `size` bytes; raw reshaped to (244, 324),
    anything else through cv2.imdecode."""
    length, _routing, _function = struct.unpack("<HBB", _rx(sock, 4))
    magic, width, height, depth, fmt, size = struct.unpack("<BHHBBI", _rx(sock, length - 2))
    assert magic == 0xBC
    stream = bytearray()
    while len(stream) < size:
        length, _dst, _src = struct.unpack("<HBB", _rx(sock, 4))
        stream.extend(_rx(sock, length - 2))
    if fmt == 0:
        img = np.frombuffer(stream, np.uint8)
        img.shape = (244, 324)
        return (width, height, depth, fmt, size), cv2.cvtColor(img, cv2.COLOR_BayerBG2BGRA)
    decoded = cv2.imdecode(np.frombuffer(stream, np.uint8), cv2.IMREAD_UNCHANGED)
    assert decoded is not None
    return (width, height, depth, fmt, size), decoded


def test_the_stock_viewer_reads_the_emulated_deck_in_both_formats() -> None:
    for fmt, shape in (("jpeg", (324, 324)), ("raw", (244, 324, 4))):
        with sitl("--camera-port", "0", "--camera-format", fmt, uris=2) as vehicle:
            host, port = vehicle.uris[1].removeprefix("tcp://").rsplit(":", 1)
            assert host == "127.0.0.1"
            vehicle.send("person 1 2.5 0 90 0")
            with socket.create_connection((host, int(port)), timeout=10) as sock:
                for _ in range(5):
                    header, img = _stock_viewer_frame(sock)
                    assert img.shape == shape and header[0] == 324
            assert img.std() > 5  # (a picture, not a blank)


# --- a hostile deck ------------------------------------------------------------------------------------
def _packet(data: bytes) -> bytes:
    return cpx.Packet(3, 4, cpx.Function.APP, data).encode()


def _frame(data: bytes, packets: int | None = None) -> bytes:
    """A JPEG frame's packets on the wire (only its first `packets` of them)."""
    header = cpx.ImageHeader(324, 324, 1, cpx.Format.JPEG, len(data))
    return b"".join(p.encode() for p in cpx.image_packets(header, data)[:packets])


@contextmanager
def _deck(script: list[bytes]) -> Iterator[int]:
    """A TCP server on loopback sending one script per connection, then closing it."""
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    listener.settimeout(0.2)
    stop = threading.Event()

    def serve() -> None:
        for wire in script:
            while not stop.is_set():
                try:
                    conn, _ = listener.accept()
                    break
                except TimeoutError:
                    continue
            else:
                return
            with conn:
                conn.sendall(wire)
        stop.wait()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield port
    finally:
        stop.set()
        thread.join(5)
        listener.close()


def test_a_hostile_deck_is_counted_and_survived_and_good_frames_still_come() -> None:
    ok, good = cv2.imencode(".jpg", np.random.default_rng(0).integers(0, 255, (324, 324), np.uint8))
    assert ok
    good_frame = _frame(good.tobytes())
    first = b"".join([
        good_frame,
        _packet(b"\xbd" + bytes(10)),  # a bad magic
        _frame(good.tobytes(), packets=3),  # truncated: the next header comes mid-frame
        _packet(cpx.HEADER.pack(cpx.MAGIC, 324, 324, 1, 1, 1 << 30)),  # oversized
        _frame(b"not a jpeg at all"),  # undecodable
        good_frame,
    ])
    second = good_frame + b"\xff\xff\x63\x05" + bytes(64)  # then the framing is lost: dropped
    third = good_frame * 3
    bus = Bus()
    frames: list[FrontFrame] = []
    bus.on(FrontFrame, frames.append)
    with _deck([first, second, third]) as port:
        link = CameraLink(bus, f"tcp://127.0.0.1:{port}").start()
        try:
            eventually(lambda: len(frames) == 6, 20, "the good frames of three connections")
            stats = link.stats()
        finally:
            link.stop()
    assert all(f.data == good.tobytes() and (f.width, f.height, f.format) == (324, 324, "jpeg") for f in frames)
    assert (stats.bad_magic, stats.truncated, stats.oversized, stats.undecodable) == (1, 1, 1, 1)
    assert stats.connections_lost >= 2 and stats.dropped >= 4
    assert stats.frames == 6


def test_a_deck_that_is_not_there_yet_is_reached_once_it_is() -> None:
    placeholder = socket.create_server(("127.0.0.1", 0))
    port = placeholder.getsockname()[1]
    placeholder.close()  # (a free port nobody listens on, for now)
    bus = Bus()
    frames: list[FrontFrame] = []
    bus.on(FrontFrame, frames.append)
    link = CameraLink(bus, f"tcp://127.0.0.1:{port}").start()
    try:
        eventually(lambda: "cannot reach" in link.last_error, 10, "the link saying it cannot reach the deck")
        with sitl("--camera-port", str(port), uris=2):
            eventually(lambda: len(frames) >= 3, 30, "frames once the deck is up")
    finally:
        link.stop()
    assert not link.stats().connected or frames
