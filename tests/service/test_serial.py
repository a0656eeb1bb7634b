"""Stock cflib over its serial driver (CPX framing) to the emulated firmware on a real pty."""

from __future__ import annotations

import os
import random
import select
import tempfile
import time
from collections.abc import Iterator

import pytest
from cflib.crazyflie.log import LogConfig

from firmware_bridge.firmware import Firmware
from firmware_bridge.serial_server import SerialServer, _xor
from protocols import appchannel as app
from protocols import crtp
from tests.stations import connect_cflib, sitl, status_reply
from tests.waiting import eventually

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="the /dev/ttyUSB<n> link cflib needs takes root")


def _free_usb_name() -> str:
    for n in range(40, 100):
        path = f"/dev/ttyUSB{n}"
        if not os.path.lexists(path):
            return path
    pytest.skip("no free /dev/ttyUSB<n> name")


@pytest.fixture
def serial_server() -> Iterator[SerialServer]:
    server = SerialServer(Firmware(seed=5), _free_usb_name()).start()
    try:
        yield server
    finally:
        server.stop()
    assert not os.path.lexists(server.link_path)


@pytest.fixture
def sitl_serial_uri() -> Iterator[str]:
    """`beavis-gs sitl --serial /dev/ttyUSB<n>` as a child process; its link is gone afterwards."""
    path = _free_usb_name()
    with sitl("--serial", path, uris=2) as vehicle:  # the UDP URI, then the serial one
        assert vehicle.uris[1] == f"serial://{os.path.basename(path)}", vehicle.uris
        yield vehicle.uris[1]
    assert not os.path.lexists(path)


def test_stock_cflib_connects_to_sitl_over_serial_and_streams(sitl_serial_uri: str) -> None:
    cf = connect_cflib(sitl_serial_uri, tempfile.mkdtemp())
    try:
        assert "range" in cf.log.toc.toc and "beavis" in cf.param.toc.toc
        block = LogConfig("fast", period_in_ms=10)
        block.add_variable("gyro.z", "FP16")
        block.add_variable("range.zrange")
        samples: list[dict] = []
        block.data_received_cb.add_callback(lambda ts, d, c: samples.append(d))
        cf.log.add_config(block)
        block.start()
        time.sleep(2.0)
        block.stop()
        assert len(samples) >= 2.0 * 95, len(samples)
        cf.param.set_value("beavis.watchdogMs", 350)
        eventually(lambda: cf.param.get_value("beavis.watchdogMs") == "350", 3.0, "the parameter written", 0.05)
        replies: list[bytes] = []
        cf.appchannel.packet_received.add_callback(lambda data: replies.append(bytes(data)))
        cf.appchannel.send_packet(app.Disarm(seq=9).encode())
        status = status_reply(replies)
        assert status is not None and status.last_seq == 9, replies[:3]
    finally:
        cf.close_link()


def _host_frame(crtp_packet: bytes) -> bytes:
    data = bytes([(3 << 3) | 1, 3]) + crtp_packet  # host -> STM32, CRTP
    head = bytes([0xFF, len(data)])
    return head + data + bytes([_xor(head + data)])


def test_random_serial_bytes_never_stop_the_emulator_answering(serial_server: SerialServer) -> None:
    """100k random bytes in bursts, a valid echo request after each: every one is answered."""
    fd = os.open(serial_server.link_path, os.O_RDWR | os.O_NOCTTY)
    try:
        import termios
        import tty

        tty.setraw(fd)
        os.write(fd, b"\xff\x00")  # answer the sync
        rnd = random.Random(11)
        answered = 0
        for k in range(100):
            os.write(fd, rnd.randbytes(1000))
            token = k.to_bytes(2, "little")
            want = crtp.packet(crtp.Port.LINK, crtp.LinkChannel.ECHO, token)
            seen = bytearray()
            for _ in range(5):  # a valid frame may be swallowed by a garbage frame's length: resend
                os.write(fd, _host_frame(want))
                deadline = time.monotonic() + 0.3
                while time.monotonic() < deadline and want not in seen:
                    r, _, _ = select.select([fd], [], [], 0.05)
                    if r:
                        seen += os.read(fd, 4096)
                if want in seen:
                    answered += 1
                    break
        termios.tcflush(fd, termios.TCIOFLUSH)
        assert answered == 100
        assert all(t.is_alive() for t in serial_server._threads)
    finally:
        os.close(fd)
