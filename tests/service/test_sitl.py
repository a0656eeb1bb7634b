"""Stock cflib, unmodified, against `beavis-gs sitl` over real UDP on loopback."""

from __future__ import annotations

import json
import random
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest
from cflib.crazyflie.log import LogConfig

from firmware_bridge.firmware import Firmware
from firmware_bridge.udp_server import UdpServer
from protocols import appchannel as app
from protocols import crtp
from tests.stations import connect_cflib, sitl, status_reply
from tests.waiting import eventually


@pytest.fixture
def sitl_uri() -> Iterator[str]:
    """`beavis-gs sitl` as a child process on a free port; stopped and reaped afterwards."""
    with sitl() as vehicle:
        assert vehicle.uri.startswith("udp://127.0.0.1:"), vehicle.uri
        yield vehicle.uri


def test_stock_cflib_connects_reads_tocs_streams_writes_params_and_talks_app(sitl_uri: str, tmp_path) -> None:
    cf = connect_cflib(sitl_uri, str(tmp_path))
    try:
        log_names = {f"{g}.{n}" for g, names in cf.log.toc.toc.items() for n in names}
        assert {
            "pm.vbat",
            "range.zrange",
            "motion.deltaX",
            "gyro.z",
            "acc.z",
            "motor.m1",
            "supervisor.info",
            "beavis.seq",
        } <= log_names
        param_names = {f"{g}.{n}" for g, names in cf.param.toc.toc.items() for n in names}
        assert {
            "motorPowerSet.enable",
            "motorPowerSet.m4",
            "pm.lowVoltage",
            "pm.criticalLowVoltage",
            "beavis.watchdogMs",
        } <= param_names
        assert cf.param.toc.get_element_by_complete_name("beavis.watchdogMs").is_persistent()

        block = LogConfig("fast", period_in_ms=10)
        for name in ("gyro.z", "acc.x", "acc.y", "acc.z"):
            block.add_variable(name, "FP16")
        for name in ("range.zrange", "motion.deltaX", "motion.deltaY", "motion.squal"):
            block.add_variable(name)
        samples: list[dict] = []
        block.data_received_cb.add_callback(lambda ts, data, conf: samples.append(data))
        cf.log.add_config(block)
        block.start()
        time.sleep(3.0)
        block.stop()
        assert len(samples) >= 3.0 * 95, len(samples)
        assert abs(samples[-1]["acc.z"] - 1.0) < 0.05  # resting on the floor: 1 g

        cf.param.set_value("beavis.watchdogMs", 450)
        eventually(lambda: cf.param.get_value("beavis.watchdogMs") == "450", 3.0, "the parameter written", 0.05)

        replies: list[bytes] = []
        cf.appchannel.packet_received.add_callback(lambda data: replies.append(bytes(data)))
        cf.appchannel.send_packet(app.Arm(seq=7).encode())
        status = status_reply(replies)
        assert status is not None and status.armed == 1 and status.last_seq == 7, replies[:3]
    finally:
        cf.close_link()


def _echo(sock: socket.socket, addr: tuple, token: bytes) -> int:
    """1 if the echo comes back; UDP may drop a request in a burst, so ask up to three times."""
    for _ in range(3):
        sock.sendto(token, addr)
        try:
            while sock.recv(64) != token:  # skip what the garbage provoked (log data, status)
                pass
            return 1
        except TimeoutError:
            continue
    return 0


def test_garbage_datagrams_never_stop_the_emulator_answering() -> None:
    """100k random datagrams with valid echo requests interleaved: every echo comes back."""
    server = UdpServer(Firmware(seed=1), port=0).start()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.5)
    try:
        rnd = random.Random(7)
        echoes = 0
        for k in range(100_000):
            sock.sendto(rnd.randbytes(rnd.randrange(0, 40)), (server.host, server.port))
            if k % 1000 == 999:
                token = crtp.packet(crtp.Port.LINK, crtp.LinkChannel.ECHO, k.to_bytes(4, "little"))
                echoes += _echo(sock, (server.host, server.port), token)
        assert echoes == 100
        assert all(t.is_alive() for t in server._threads)
    finally:
        sock.close()
        server.stop()


def test_corruption_flips_one_bit_and_rejects_a_bad_share() -> None:
    server = UdpServer(Firmware(), port=0)
    try:
        server.set_corrupt(1.0)
        data = bytes(range(20))
        bad = server._mangle(data)
        assert sum(bin(a ^ b).count("1") for a, b in zip(data, bad, strict=False)) == 1
        with pytest.raises(ValueError, match="corruption"):
            server.set_corrupt(1.5)
    finally:
        server.sock.close()


def test_thermal_frames_cross_the_link_whole_and_show_what_lies_below(tmp_path) -> None:
    """Through cflib to the station's link: 4 frames a second, the floor at room temperature, then
    a warm patch put under the vehicle; with datagrams corrupted, frames are lost and counted but
    none is shown wrong."""
    from groundstation.adapters.link.vehicle import VehicleLink
    from groundstation.core.bus import Bus
    from protocols.messages import ThermalFrame

    bus = Bus()
    frames = bus.subscribe(ThermalFrame, depth=1000)
    with sitl() as vehicle:
        link = VehicleLink(bus, str(tmp_path), lost_after_s=2.0)
        link.open(vehicle.uri, timeout_s=10.0)
        try:
            time.sleep(0.5)
            frames.drain()
            time.sleep(3.0)
            floor = frames.drain()
            vehicle.send("obstacle -0.5 0.5 -0.5 0.5 0 60 45")  # a 45 C patch on the floor, under the vehicle
            time.sleep(1.0)
            warm = frames.drain()
            # At 5 % a frame's 37 chunks came through whole one time in seven, and a few seconds
            # could pass without a whole frame to report the drops by (a flaky test): at 2 % about
            # half come whole and half are dropped.
            vehicle.send("corrupt 0.02")
            time.sleep(5.0)
            corrupted = frames.drain()
        finally:
            link.close()
    assert 11 <= len(floor) <= 13 and floor[-1].dropped == 0  # 4 Hz
    for f in floor:
        assert (f.width, f.height, len(f.celsius)) == (32, 24, 768) and 18.0 < f.min_c and f.max_c < 24.0
    assert 40.0 < float(np.median(warm[-1].celsius)) < 50.0  # on the floor, it sees nothing but the patch
    assert corrupted and corrupted[-1].dropped > 0
    assert all(40.0 < f.min_c and f.max_c < 50.0 for f in corrupted)  # no frame shown with a wrong pixel


def test_the_vehicle_stands_on_and_sees_the_world_it_is_given(tmp_path) -> None:
    """`sitl --world FILE`: powered on over a warm roof, the vehicle stands on it and its camera
    sees the roof; the ground's temperature is the file's."""
    from groundstation.adapters.link.vehicle import VehicleLink
    from groundstation.core.bus import Bus
    from protocols.control_lines import SimTruth
    from protocols.messages import Telemetry, ThermalFrame

    world = tmp_path / "world.json"
    world.write_text(json.dumps({"ground_c": 5.0, "roofs": [
        {"name": "warm", "box": [-0.5, -0.5, 0.5, 0.5], "height_m": 0.5, "temp_c": 30.0}]}))
    bus = Bus()
    frames, telemetry = bus.subscribe(ThermalFrame, depth=100), bus.subscribe(Telemetry, depth=1000)
    with sitl("--world", str(world)) as vehicle:
        vehicle.send("truth")
        assert vehicle.proc.stdout is not None
        truth = SimTruth.decode(vehicle.proc.stdout.readline())
        link = VehicleLink(bus, str(tmp_path), lost_after_s=2.0)
        link.open(vehicle.uri, timeout_s=10.0)
        try:
            time.sleep(1.5)
        finally:
            link.close()
    assert truth.position_m[2] == pytest.approx(0.5, abs=0.02)  # on the roof, not the floor
    seen = frames.drain()
    assert seen and 27.0 < float(np.median(seen[-1].celsius)) < 33.0
    assert all(t.zrange_mm < 150 for t in telemetry.drain())  # the roof just below it
