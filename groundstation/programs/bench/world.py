"""`bench world`: what a world file costs the emulated vehicle's 10 ms tick, the built-in block
against a world at every limit the world file allows (`protocols.world.crowded`), in the same run.

The emulator's own `Firmware.tick` is timed, the whole tick: the app, the plant (whose ToF asks the
terrain its height every tick) and, once a subpage, the thermal camera's frame of the terrain under
it. The vehicle is held over the crowded block's centre at three heights up to the ToF's range,
where the camera sees all of it. The limit holds when the dearest tick, a frame's, stays inside one
tick: the clock then catches up on the next."""

from __future__ import annotations

import statistics
import time

import numpy as np

from firmware_bridge.firmware import TICK_S, Firmware
from protocols.json_types import JsonObject
from protocols.telemetry import TOF_MAX_M
from protocols.world import CORNERS_MAX, LEAKS_MAX, World, block, crowded

HEIGHTS_M = (1.5, 2.5, TOF_MAX_M - 0.1)


def _ticks_ms(world: World, z_m: float, seconds: float) -> list[float]:
    """Each tick's wall time (ms) over `seconds` of vehicle time, the vehicle held at (0, 0, z_m)."""
    fw = Firmware(seed=1, world=world)
    times = []
    for _ in range(round(seconds / TICK_S)):
        fw.plant.pos[0] = (0.0, 0.0, z_m)
        t0 = time.perf_counter()
        fw.tick()
        times.append((time.perf_counter() - t0) * 1e3)
    return times[10:]  # (the first ticks compile and warm the caches)


def bench_world(seconds: float = 5.0) -> JsonObject:
    """Mean and dearest tick of the block and of the crowded world at each height, and their ratios."""
    worlds = {"block": block(), "crowded": crowded()}
    out: dict[str, dict[str, dict[str, float]]] = {name: {} for name in worlds}
    for z in HEIGHTS_M:
        for name, world in worlds.items():  # (turn about, so that a busy spell falls on both)
            ms = _ticks_ms(world, z, seconds)
            out[name][f"{z:g}m"] = {"mean_ms": round(statistics.fmean(ms), 3),
                                    "p99_ms": round(float(np.percentile(ms, 99)), 3),
                                    "max_ms": round(max(ms), 3)}
    worst = max(v["p99_ms"] for v in out["crowded"].values())
    return {
        "tick_ms": out,
        "limits": {"roofs": 200, "leaks": LEAKS_MAX, "corners": CORNERS_MAX},
        "ratio_mean_crowded_vs_block": {z: round(out["crowded"][z]["mean_ms"] / out["block"][z]["mean_ms"], 2)
                                        for z in out["block"]},
        "worst_p99_ms": worst,
        "tick_budget_ms": TICK_S * 1e3,
        "met": worst <= TICK_S * 1e3,
    }
