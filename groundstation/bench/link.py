"""`bench link`: the radio budget of flying BEAVIS, measured on the real link (cflib over UDP to
the emulated firmware in its own process, as the service runs it) while the host loop holds hover
at 100 Hz."""

from __future__ import annotations

import tempfile
import time
from typing import Any

import numpy as np

from groundstation.bus import Bus
from groundstation.flight.command import Command
from groundstation.flight.controller import Mode
from groundstation.link.emulator import Emulator
from groundstation.link.vehicle import ESB_OVERHEAD_BYTES, RADIO_BPS, VehicleLink
from groundstation.session.control_loop import ControlLoop
from protocols.messages import LinkHealth, MotorCommandSent


def bench_link(seconds: float = 10.0) -> dict[str, Any]:
    emulator = Emulator(seed=4)
    bus = Bus()
    health = bus.subscribe(LinkHealth.TOPIC, depth=1000)
    sent = bus.subscribe(MotorCommandSent.TOPIC, depth=100_000)
    link = VehicleLink(bus, tempfile.mkdtemp())
    try:
        link.open(emulator.uri)
        loop = ControlLoop(bus, link)
        link.arm()
        time.sleep(1.5)  # at rest on the floor: the estimator learns its biases
        loop.command(Command(Mode.HOLD, (0.0, 0.0, 1.5)))
        time.sleep(3.0)
        health.drain()
        sent.drain()
        time.sleep(seconds)
        loop.stop()
    finally:
        link.close()
        emulator.stop()
    rows = [h for h in health.drain() if h.connected]
    latency = [m.tick_latency_ns / 1e6 for m in sent.drain()]

    def mean(field: str) -> float:
        return round(float(np.mean([getattr(r, field) for r in rows])), 1)

    return {
        "up_pps": mean("up_pps"),
        "down_pps": mean("down_pps"),
        "up_bps": mean("up_bps"),
        "down_bps": mean("down_bps"),
        "loss_pct": mean("loss_pct"),
        "rtt_ms_p50": round(float(np.nanmedian([r.rtt_ms for r in rows])), 2),
        "radio_share": round(float(np.mean([r.radio_share for r in rows])), 4),
        "radio_bps": RADIO_BPS,
        "esb_overhead_bytes_per_packet": ESB_OVERHEAD_BYTES,
        "tick_latency_ms": {
            "p50": round(float(np.percentile(latency, 50)), 3),
            "p99": round(float(np.percentile(latency, 99)), 3),
            "max": round(float(np.max(latency)), 3),
        },
        "seconds": len(rows),
        "note": "telemetry 100 Hz (22 B) + 10 Hz (19 B) down, MotorCommand 100 Hz (13 B) up; "
                "the radio share adds the assumed ESB framing per packet",
    }
