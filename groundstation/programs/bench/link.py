"""`bench link`: the radio budget of flying BEAVIS, measured on the real link (cflib over UDP to
the emulated firmware in its own process, as the service runs it) while the host loop holds hover
at 100 Hz."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from groundstation.adapters.link.emulator import Emulator
from groundstation.adapters.link.vehicle import VehicleLink
from groundstation.core.bus import Bus
from groundstation.core.flight.command import Command
from groundstation.core.flight.controller import Mode
from groundstation.service.session.control_loop import ControlLoop
from protocols.crtp import ESB_OVERHEAD_BYTES, RADIO_BPS
from protocols.json_types import JsonObject
from protocols.messages import LinkHealth, MotorCommandSent, ThermalFrame


def _hover(seconds: float, thermal: str) -> JsonObject:
    """Hold a hover at 1.5 m for `seconds` over the real link; what the link and the loop saw."""
    emulator = Emulator(Path(tempfile.mkdtemp(prefix="beavis-bench-")), seed=4, thermal=thermal)
    bus = Bus()
    health = bus.subscribe(LinkHealth, depth=1000)
    sent = bus.subscribe(MotorCommandSent, depth=100_000)
    frames = bus.subscribe(ThermalFrame, depth=10_000)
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
        first = frames.drain()[-1:]
        gaps_before = loop.telemetry_gaps
        time.sleep(seconds)
        loop.stop()
        gaps = loop.telemetry_gaps - gaps_before
    finally:
        link.close()
        emulator.stop()
    rows = [h for h in health.drain() if h.connected]
    latency = [m.tick_latency_ns / 1e6 for m in sent.drain()]
    got = frames.drain()

    def mean(field: str) -> float:
        return round(float(np.mean([getattr(r, field) for r in rows])), 1)

    return {
        "up_pps": mean("up_pps"), "down_pps": mean("down_pps"), "up_bps": mean("up_bps"), "down_bps": mean("down_bps"),
        "loss_pct": mean("loss_pct"), "rtt_ms_p50": round(float(np.nanmedian([r.rtt_ms for r in rows])), 2),
        "radio_share": round(float(np.mean([r.radio_share for r in rows])), 4),
        "tick_latency_ms": {"p50": round(float(np.percentile(latency, 50)), 3),
                            "p99": round(float(np.percentile(latency, 99)), 3),
                            "max": round(float(np.max(latency)), 3)},
        "loop_telemetry_gaps": gaps,
        "thermal_fps": round(len(got) / seconds, 2),
        "thermal_dropped": (got[-1].dropped - (first[0].dropped if first else 0)) if got else 0,
        "seconds": len(rows),
    }


def bench_link(seconds: float = 10.0) -> JsonObject:
    """The vehicle as it flies (thermal camera on), and the same hover without the camera as the
    baseline, in one run: what the camera costs the radio, and that the loop loses no sample."""
    bare = _hover(seconds, thermal="off")
    out = _hover(seconds, thermal="on")
    return {
        **out,
        "radio_bps": RADIO_BPS,
        "esb_overhead_bytes_per_packet": ESB_OVERHEAD_BYTES,
        "without_thermal": bare,
        "thermal_radio_share": round(out["radio_share"] - bare["radio_share"], 4),
        "note": "telemetry 100 Hz (22 B) + 10 Hz (19 B) down, MotorCommand 100 Hz (13 B) up, thermal frames 4 Hz "
                "(37 chunks of 31 B) down; the radio share adds the assumed ESB framing per packet",
    }
