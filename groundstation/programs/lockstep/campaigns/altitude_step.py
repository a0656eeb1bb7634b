"""`campaign altitude-step`: the paper's acrylic sheet: the ToF separation steps from 1.75 m to 0.75 m
at t = 0.5 s; how long until the vehicle is back at 1.75 m above it."""

from __future__ import annotations

import math

import numpy as np

from firmware_bridge.plant import Plant
from firmware_bridge.terrain import Box, Terrain
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.programs.lockstep.campaigns.common import gusty
from groundstation.programs.lockstep.engine import Engine, Task
from groundstation.programs.lockstep.harness import lockstep
from groundstation.programs.lockstep.scenario import take_off_at

STEP_FROM_M = 1.75
STEP_TO_M = 0.75
STEP_BAND_M = 0.10
STEP_WIND_MPS = 0.5  # the room's draughts: the paper's sheet was shown indoors, never in still air


def over_every(times_s: np.ndarray, q: float) -> float | None:
    """The q-th percentile of every trial's time, a trial never back counted as slower than all
    (NaN: not back); None when the percentile falls on such a trial (it cannot be given in seconds)."""
    ranked = np.sort(np.where(np.isnan(times_s), np.inf, times_s))
    at = q / 100.0 * (ranked.size - 1)
    if ranked.size == 0 or not math.isfinite(ranked[math.ceil(at)]):
        return None
    return round(float(np.percentile(ranked[: math.ceil(at) + 1], 100.0 * at / max(math.ceil(at), 1))), 3)


def run(n: int = 200, seed: int = 0, wind_mps: float = STEP_WIND_MPS, engine: Engine | None = None,
        params: FlightParams | None = None) -> dict:
    """The step response of `n` vehicles, in one task (one batch)."""
    return (engine or Engine()).map([Task(step_response, (n, seed, wind_mps, params), n, "the step flights")])[0]


def step_response(n: int, seed: int, wind_mps: float, params: FlightParams | None = None) -> dict:
    """The paper's acrylic sheet: at t = 0.5 s a 1 m tall sheet under the vehicle cuts the ToF
    separation from 1.75 m to 0.75 m; time until the separation is back within 0.1 m of 1.75 m."""
    settle_s = 15.0
    t_step = settle_s + 0.5
    sheet = Box(-3.0, 3.0, -3.0, 3.0, STEP_FROM_M - STEP_TO_M, appears_s=t_step)
    plant = Plant(n, seed=seed, wind=gusty(wind_mps), terrain=Terrain([sheet]))
    core = FlightCore(n, seed=seed + 1, params=params)
    core.setpoints.follow_terrain[:] = True
    back = np.full(n, np.nan)
    min_sep = np.full(n, np.inf)

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, STEP_FROM_M)
        if t >= t_step:
            sep = p.pos[:, 2] - p.floor_m
            np.minimum(min_sep, sep, out=min_sep)
            hit = np.isnan(back) & (np.abs(sep - STEP_FROM_M) <= STEP_BAND_M)
            back[hit] = t - t_step

    lockstep(plant, core, t_step + 10.0, hook)
    return {
        "response_p50_s": over_every(back, 50),
        "response_p90_s": over_every(back, 90),
        "recovered_pct": round(100.0 * float(np.isfinite(back).mean()), 1),
        "n": n,
        "not_back_in_10_s": int(np.isnan(back).sum()),
        "min_separation_m": round(float(min_sep.min()), 3),
        # every trial's time back in the band (those never back are left out), for the campaign report's CDF
        "response_times_s": sorted(round(float(v), 3) for v in back[np.isfinite(back)]),
        "wind_mps": wind_mps,
        "band_m": STEP_BAND_M,
        "paper": {"response_p90_s": 2.1},
    }


