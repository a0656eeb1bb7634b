"""The host control loop flying the emulated vehicle through the real link (cflib over UDP), in
real time: the loop the service runs, not a test-only copy."""

from __future__ import annotations

import os
import subprocess
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from cflib.crazyflie.log import LogConfig

from groundstation.adapters.link.errors import LinkError
from groundstation.adapters.link.vehicle import VehicleLink
from groundstation.core.bus import Bus
from groundstation.core.flight.command import Command
from groundstation.core.flight.controller import Mode
from groundstation.service.session.control_loop import ControlLoop
from protocols.scheduling import FLIGHT_PRIORITY, real_time
from tests.stations import Sitl, sitl


@pytest.fixture
def vehicle() -> Iterator[Sitl]:
    with sitl() as v:
        yield v


@contextmanager
def _as_the_flight_process() -> Iterator[None]:
    """This thread, and the link's threads it starts, at the priority the service's flight process
    runs at (on 2 cores shared with other tests' stations an ordinary thread can go 0.3 s without
    reading telemetry, and the link then counts as lost)."""
    policy, param, nice = os.sched_getscheduler(0), os.sched_getparam(0), os.getpriority(os.PRIO_PROCESS, 0)
    real_time(FLIGHT_PRIORITY)
    try:
        yield
    finally:
        os.sched_setscheduler(0, policy, param)
        os.setpriority(os.PRIO_PROCESS, 0, nice)


def _hover(vehicle: Sitl, tmp_path: Path, losses: tuple[float, ...]) -> list[np.ndarray]:
    """Take off to 1.5 m, settle, then 60 s of hold at each link loss in turn (one flight: the
    take-off is flown once); the true altitude over each of those minutes."""
    with _as_the_flight_process():
        return _hover_minutes(vehicle, tmp_path, losses)


def _hover_minutes(vehicle: Sitl, tmp_path: Path, losses: tuple[float, ...]) -> list[np.ndarray]:
    bus = Bus()
    link = VehicleLink(bus, str(tmp_path))
    link.open(vehicle.uri, timeout_s=10.0)
    loop = ControlLoop(bus, link)
    truth: list[float] = []
    minutes: list[np.ndarray] = []
    record = threading.Event()
    block = LogConfig("truth", period_in_ms=50)  # the test's own view of the world, not the loop's
    block.add_variable("sim.z", "float")

    def on_truth(_ts: int, d: dict[str, float], _conf: LogConfig) -> None:
        if record.is_set():
            truth.append(d["sim.z"])

    block.data_received_cb.add_callback(on_truth)
    assert link.cf is not None
    link.cf.log.add_config(block)
    block.start()
    try:
        link.arm()
        time.sleep(1.5)  # at rest on the floor: the estimator learns its biases
        loop.command(Command(Mode.HOLD, (0.0, 0.0, 1.5)))
        time.sleep(12.0)
        for loss in losses:
            vehicle.send(f"loss {loss}")
            time.sleep(1.0)  # (the loss in force before the minute counts)
            record.set()
            time.sleep(60.0)
            record.clear()
            minutes.append(np.array(truth))
            truth.clear()
    finally:
        loop.stop()
        link.close()
    assert loop.ticks > 0 and loop.send_errors == 0
    return minutes


LOSS_TOLERANCE_M = ((0.0, 0.10), (0.10, 0.20))  # (link loss, the most the true altitude may stray)


def test_the_host_loop_holds_hover_for_a_minute_over_udp_lossless_then_lossy(vehicle: Sitl, tmp_path: Path) -> None:
    minutes = _hover(vehicle, tmp_path, tuple(loss for loss, _ in LOSS_TOLERANCE_M))
    for (loss, tolerance), z in zip(LOSS_TOLERANCE_M, minutes, strict=True):
        assert len(z) > 0.5 * 60 * 20, loss  # the truth block itself crosses the lossy link
        assert np.max(np.abs(z - 1.5)) <= tolerance, (loss, z.min(), z.max())


def test_a_silent_peer_times_out_with_a_clear_error(tmp_path) -> None:
    import socket

    quiet = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    quiet.bind(("127.0.0.1", 0))  # bound, never answers
    try:
        with pytest.raises(LinkError, match="no answer within 1.0 s"):
            VehicleLink(Bus(), str(tmp_path)).open(f"udp://127.0.0.1:{quiet.getsockname()[1]}", timeout_s=1.0)
    finally:
        quiet.close()


def _open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_a_two_second_link_cut_stops_the_motors_and_the_link_recovers(tmp_path) -> None:
    with _as_the_flight_process():  # (the vehicle in this process too: its threads at the loop's priority)
        _cut_and_recover(tmp_path)


def _cut_and_recover(tmp_path: Path) -> None:
    from firmware_bridge.firmware import Firmware
    from firmware_bridge.udp_server import UdpServer
    from protocols.messages import LinkEvent, LinkHealth

    escaped: list[BaseException] = []
    old_hook = threading.excepthook
    threading.excepthook = lambda args: escaped.append(args.exc_value or args.exc_type())
    threads_before, fds_before = threading.active_count(), _open_fds()
    fw = Firmware(seed=3)
    server = UdpServer(fw, port=0).start()
    bus = Bus()
    events = bus.subscribe(LinkEvent)
    health = bus.subscribe(LinkHealth)
    link = VehicleLink(bus, str(tmp_path))
    try:
        link.open(server.uri, timeout_s=10.0)
        loop = ControlLoop(bus, link)
        link.arm()
        time.sleep(1.5)
        loop.command(Command(Mode.HOLD, (0.0, 0.0, 1.5)))
        time.sleep(10.0)
        while not events.queue.empty():
            events.get()
        t_cut = time.monotonic()
        server.cut(2.0)
        lost = events.get(timeout=2.0)
        assert not lost.connected and lost.t_ns / 1e9 - t_cut <= 0.5
        while (h := health.get(timeout=2.0)).connected:
            pass
        assert h.t_ns == lost.t_ns  # health reports the loss with the event, not at its next 1 s report
        back = events.get(timeout=5.0)
        assert back.connected and back.t_ns / 1e9 - (t_cut + 2.0) <= 1.0
        # The vehicle side: motors stopped within the watchdog time + 20 ms of the last command.
        assert fw.watchdog_tripped_at is not None
        assert fw.watchdog_tripped_at - fw.last_command_at_before(t_cut) <= 0.300 + 0.020
        time.sleep(8.0)  # and it flies again: back at its hold height
        assert abs(float(fw.plant.pos[0, 2]) - 1.5) < 0.15
        assert fw.watchdog_tripped is False and loop.ticks > 0
        loop.stop()
    finally:
        link.close()
        server.stop()
        threading.excepthook = old_hook
    time.sleep(1.5)  # cflib joins its handler threads with a timeout
    assert threading.active_count() <= threads_before, [t.name for t in threading.enumerate()]
    assert _open_fds() <= fds_before
    assert not escaped, escaped


def test_a_frozen_host_is_not_a_lost_link(vehicle: Sitl, tmp_path: Path) -> None:
    """The ground station itself stopped for 0.5 s (a stalled VM, swapping): the vehicle kept
    talking, its telemetry waits in the socket, and the link is not reported lost."""
    from protocols.messages import LinkEvent

    bus = Bus()
    events = bus.subscribe(LinkEvent)
    link = VehicleLink(bus, str(tmp_path))
    try:
        link.open(vehicle.uri, timeout_s=10.0)
        events.get(timeout=1.0)  # "connected"
        for _ in range(3):
            time.sleep(1.0)
            subprocess.run(["sh", "-c", f"kill -STOP {os.getpid()}; sleep 0.5; kill -CONT {os.getpid()}"], check=True)
        time.sleep(0.5)
        assert events.queue.empty(), [(e.connected, e.reason) for e in list(events.queue.queue)]
        assert link.connected
    finally:
        link.close()


def test_telemetry_handled_late_is_not_a_lost_link(vehicle: Sitl, tmp_path: Path) -> None:
    """cflib's handler thread held up for a second (a slow subscriber, a starved thread) while the
    vehicle's packets keep arriving: the link judges silence from their arrival, so it is not lost;
    then a real silence is still seen within the link timeout."""
    from protocols.messages import LinkEvent, Telemetry

    bus = Bus()
    events = bus.subscribe(LinkEvent)
    link = VehicleLink(bus, str(tmp_path))
    held = threading.Event()

    def slow_once(_tm: Telemetry) -> None:
        if not held.is_set():
            held.set()
            time.sleep(1.0)  # (in cflib's thread: every packet after this one waits in its queue)

    try:
        link.open(vehicle.uri, timeout_s=10.0)
        assert events.get(timeout=1.0).connected
        time.sleep(0.5)
        bus.on(Telemetry, slow_once)
        time.sleep(2.0)
        assert held.is_set() and events.queue.empty(), [(e.connected, e.reason) for e in list(events.queue.queue)]
        t_cut = time.monotonic()
        vehicle.send("cut 3")
        lost = events.get(timeout=2.0)
        assert not lost.connected and lost.t_ns / 1e9 - t_cut <= link.lost_after_s + 0.2, lost.reason
    finally:
        link.close()


def test_bench_link_reports_the_cameras_share_of_the_radio_beside_a_vehicle_without_one() -> None:
    """The keys of `bench link --json` (an interface), and the budget: with the thermal camera the
    radio carries at most half of 250 kbps, 4 frames a second arrive whole, and the 100 Hz loop
    loses no sample (a count of packets and samples, not a timing)."""
    from groundstation.programs.bench.link import bench_link

    out = bench_link(seconds=5.0)
    for key in ("up_pps", "down_pps", "radio_share", "loss_pct", "rtt_ms_p50", "tick_latency_ms", "seconds",
                "thermal_fps", "thermal_dropped", "loop_telemetry_gaps", "without_thermal", "thermal_radio_share"):
        assert key in out
    assert out["radio_share"] <= 0.5 and out["thermal_radio_share"] > 0.1 and out["without_thermal"]["thermal_fps"] == 0
    assert out["thermal_fps"] >= 3.5 and out["thermal_dropped"] == 0
    assert out["loop_telemetry_gaps"] == 0 and out["loss_pct"] == 0.0
