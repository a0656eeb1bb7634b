"""`bench sim`: vehicle-steps per second of plant + estimator + controller + fault monitor, batched
against the same work one vehicle at a time, measured in the same run."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from firmware_bridge.plant import Plant
from groundstation.core.flight.core import FlightCore
from groundstation.programs.lockstep.campaigns.common import gusty
from groundstation.programs.lockstep.harness import DT
from groundstation.programs.lockstep.scenario import take_off_at


def _flying_pair(n: int, seed: int) -> tuple[Plant, FlightCore, np.ndarray]:
    """A batch of n vehicles already airborne and holding (so every part is doing real work)."""
    plant = Plant(n, seed=seed, wind=gusty(1.0))
    core = FlightCore(n, seed=seed)
    pwm = np.zeros((n, 4))
    for _ in range(int(8.0 / DT)):
        sample = plant.step(pwm, DT)
        take_off_at(core, plant.t, 1.5)
        pwm = core.step(sample)
    return plant, core, pwm


Pairs = list[tuple[Plant, FlightCore, np.ndarray]]


def _window(pairs: Pairs, pwms: list[np.ndarray], seconds: float) -> float:
    """Vehicle-steps per second stepping every pair in turn for `seconds` (at least 20 steps)."""
    vehicles = sum(p[0].n for p in pairs)
    steps = 0
    t0 = time.perf_counter()
    while True:
        for i, (plant, core, _) in enumerate(pairs):
            pwms[i] = core.step(plant.step(pwms[i], DT))
        steps += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds and steps >= 20:
            return vehicles * steps / elapsed


def _interleaved(runs: dict[str, Pairs], min_s: float, windows: int = 5) -> dict[str, list[float]]:
    """The rates of each run over `windows` windows of min_s / windows each, the runs taking turns
    window by window: a slow spell of the machine (on this VM they last seconds) then falls on all
    of them alike, and the ratios between them stay put."""
    pwms = {name: [p[2] for p in pairs] for name, pairs in runs.items()}
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(windows):
        for name, pairs in runs.items():
            rates[name].append(_window(pairs, pwms[name], min_s / windows))
    return rates


def _ms_per_part(n: int, min_s: float) -> dict[str, float]:
    """Milliseconds per step spent in each part at N = n, in a run of its own (the timers would
    otherwise count in the rates above). At N = 1 it is the fixed cost of a step, whatever N."""
    pair = _flying_pair(n, 1)
    plant, core, _ = pair
    parts = {"plant": (plant, "step"), "estimator": (core.estimator, "update"),
             "fault_monitor": (core.monitor, "update"), "controller": (core.controller, "step")}
    spent = dict.fromkeys(parts, 0.0)
    calls = dict.fromkeys(parts, 0)

    def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            spent[name] += time.perf_counter() - t0
            calls[name] += 1
            return out
        return run

    for name, (obj, method) in parts.items():
        setattr(obj, method, timed(name, getattr(obj, method)))
    rate = _window([pair], [pair[2]], min_s)  # one window: the whole step over the parts' own steps
    out = {name: round(1e3 * spent[name] / calls[name], 3) for name in parts}
    out["total"] = round(1e3 * n / rate, 3)
    return out


def _core_tick_us(min_s: float, windows: int = 5) -> float:
    """The live station's tick: the flight core alone at N = 1 (the plant stepped apart, untimed),
    the median over windows of its mean time per step, in microseconds."""
    plant, core, pwm = _flying_pair(1, 2)
    samples = [plant.step(pwm, DT) for _ in range(100)]
    means = []
    for _ in range(windows):
        steps, t0 = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - t0) < min_s / windows or steps < 100:
            core.step(samples[steps % 100])
            steps += 1
        means.append(1e6 * elapsed / steps)
    return round(float(np.median(means)), 1)


_FIRST_STEP = ("import time; t0 = time.perf_counter(); from groundstation.programs.bench.sim import _flying_pair; "
               "_flying_pair(1, 0); print(time.perf_counter() - t0)")


def _compile_s() -> dict[str, float]:
    """Seconds from a fresh interpreter's import to the first flown steps: with numba's cache
    emptied (every kernel compiled, as on a clean clone's first run) and with it as that run left it."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for name in ("cold", "cached"):
            r = subprocess.run([sys.executable, "-c", _FIRST_STEP], capture_output=True, text=True, check=True,
                               env={**os.environ, "NUMBA_CACHE_DIR": cache})
            out[name] = round(float(r.stdout.split()[-1]), 2)
    return out


def bench_sim(min_s: float = 3.0, sizes: tuple[int, ...] = (1, 100, 1000, 10000), loop_vehicles: int = 100,
              compile_time: bool = True) -> dict:
    """Each N and the loop baseline for min_s, in interleaved windows; rates are the medians over
    the windows, the ratio the median of the windows' ratios. Also the live tick (`core_tick_us`)
    and, with `compile_time`, the kernels' cold-start compile time (`compile_s`)."""
    runs = {str(n): [_flying_pair(n, 1)] for n in sizes}
    runs["loop"] = [_flying_pair(1, 100 + i) for i in range(loop_vehicles)]
    rates = _interleaved(runs, min_s)
    top = "1000" if "1000" in rates else str(max(sizes))
    loop = rates.pop("loop")
    return {
        "steps_per_s": {n: round(float(np.median(r))) for n, r in rates.items()},
        "loop_steps_per_s": round(float(np.median(loop))),
        "ratio_1000_vs_loop": round(float(np.median(np.array(rates[top]) / np.array(loop))), 1),
        "loop_vehicles": loop_vehicles,
        "dt_s": DT,
        "includes": "plant (motors, aero, wind, battery, sensors) + estimator + controller + beavis fault monitor",
        "ms_per_step_by_part": {str(n): _ms_per_part(n, min_s / 2) for n in (min(sizes), max(sizes))},
        "core_tick_us": _core_tick_us(min_s / 2),
        **({"compile_s": _compile_s()} if compile_time else {}),
    }
