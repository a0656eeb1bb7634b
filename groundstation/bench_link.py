"""`bench link`: the radio budget of flying BEAVIS, measured on the real link (cflib over UDP to
the emulated firmware) while the host loop holds hover at 100 Hz."""

from __future__ import annotations

import tempfile
import time

import numpy as np

from firmware_bridge.firmware import Firmware
from firmware_bridge.udp_server import UdpServer
from groundstation.bus import Bus
from groundstation.control_loop import ControlLoop
from groundstation.flight.controller import Mode
from groundstation.link import ESB_OVERHEAD_BYTES, RADIO_BPS, VehicleLink
from protocols.messages import LinkHealth, MotorCommandSent


def bench_link(seconds: float = 10.0) -> dict:
    server = UdpServer(Firmware(seed=4), port=0).start()
    bus = Bus()
    health = bus.subscribe(LinkHealth.TOPIC, depth=1000)
    sent = bus.subscribe(MotorCommandSent.TOPIC, depth=100_000)
    link = VehicleLink(bus, tempfile.mkdtemp())
    try:
        link.open(server.uri)
        loop = ControlLoop(bus, link)
        link.arm()
        time.sleep(1.5)
        loop.core.setpoints.target[0] = (0.0, 0.0, 1.5)
        loop.core.setpoints.mode[0] = Mode.HOLD
        time.sleep(3.0)
        while not health.queue.empty():
            health.get()
        while not sent.queue.empty():
            sent.get()
        time.sleep(seconds)
        loop.stop()
    finally:
        link.close()
        server.stop()
    rows = []
    while not health.queue.empty():
        h = health.get()
        if h.connected:
            rows.append(h)
    latency = []
    while not sent.queue.empty():
        latency.append(sent.get().tick_latency_ns / 1e6)
    mean = lambda f: round(float(np.mean([getattr(r, f) for r in rows])), 1)  # noqa: E731
    return {
        "up_pps": mean("up_pps"), "down_pps": mean("down_pps"), "up_bps": mean("up_bps"), "down_bps": mean("down_bps"),
        "loss_pct": mean("loss_pct"), "rtt_ms_p50": round(float(np.nanmedian([r.rtt_ms for r in rows])), 2),
        "radio_share": round(float(np.mean([r.radio_share for r in rows])), 4),
        "radio_bps": RADIO_BPS, "esb_overhead_bytes_per_packet": ESB_OVERHEAD_BYTES,
        "tick_latency_ms": {"p50": round(float(np.percentile(latency, 50)), 3), "p99": round(float(np.percentile(latency, 99)), 3),
                            "max": round(float(np.max(latency)), 3)},
        "seconds": len(rows),
        "note": "telemetry 100 Hz (22 B) + 10 Hz (19 B) down, MotorCommand 100 Hz (13 B) up; the radio share adds the assumed ESB framing per packet",
    }
