"""Campaigns: lockstep batch simulations that reproduce the paper's evaluation, each returning one
JSON-ready dict with the paper's figure beside ours under "paper"."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from firmware_bridge.atmosphere import G0, helium_lift_kg_per_m3, sphere_diameter_m, sphere_volume_m3
from firmware_bridge.params import PAPER_AXIS_SPEED_MPS, PAPER_PLANE_SPEED_MPS, PAPER_YAW_RATE_DPS, PlantParams
from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.wind import WindConfig
from groundstation.flight.controller import Mode
from groundstation.flight.core import FlightCore
from groundstation.sim.harness import DT, run
from groundstation.sim.scenario import CALIBRATE_S, Geofence, Patrol, percentile, take_off_at

Progress = Callable[[float], None] | None


def gusty(wind_mps: float) -> WindConfig:
    """Wind that never exceeds `wind_mps`: a steady quarter of it plus gusts up to the rest."""
    return WindConfig(steady_mps=0.25 * wind_mps, gust_max_mps=0.75 * wind_mps)


# --- faults ------------------------------------------------------------------------------------

FAULT_FLIGHT_S = 60.0
HOVER_HEIGHT_M = 1.5
RECOVERY_POINT = (0.0, 0.0, 0.0)


def _fault_batch(n: int, seed: int, wind_mps: float, detector: str, progress: Progress) -> dict:
    """2n flights (n with a motor cut, n without) with one detector driving the fault-tolerant switch."""
    rng = np.random.default_rng(seed)
    total = 2 * n
    has_fault = np.arange(total) < n
    motor = np.where(has_fault, rng.integers(0, 4, total), -1)
    t_fault = np.where(has_fault, rng.uniform(10.0, 40.0, total), np.inf)
    hover = rng.random(total) < 0.5
    wp = rng.uniform(-2.0, 2.0, (total, 4, 3))
    wp[:, :, 2] = rng.uniform(1.2, 2.0, (total, 4))
    wp[:, 0] = np.where(hover[:, None], [0.0, 0.0, HOVER_HEIGHT_M], wp[:, 0])

    plant = Plant(total, seed=seed + 1, wind=gusty(wind_mps), faults=FaultPlan(motor, t_fault, np.zeros(total)))
    core = FlightCore(total, detector=detector, seed=seed + 2)
    core.setpoints.recovery[:] = RECOVERY_POINT
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    fence = Geofence()
    breached = np.zeros(total, bool)

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        breached[:] |= ~fence.inside(p.pos)

    run(plant, core, FAULT_FLIGHT_S, hook, progress)

    st = core.faults
    detected_after = st.detected & (st.t_detect >= t_fault)
    early = st.detected & (st.t_detect < t_fault)
    dt_detect = np.where(detected_after & has_fault, st.t_detect - t_fault, np.nan)
    correct = detected_after & (st.motor == motor)
    dist = np.hypot(plant.pos[:, 0] - RECOVERY_POINT[0], plant.pos[:, 1] - RECOVERY_POINT[1])
    recovered = has_fault & correct & plant.on_ground & (dist <= 0.5) & ~breached & (plant.touchdown_speed_mps <= 0.5)
    nf = int(has_fault.sum())
    n_det = int((detected_after & has_fault).sum())
    return {
        "detect_p50_s": percentile(dt_detect, 50),
        "detect_p90_s": percentile(dt_detect, 90),
        "isolation_accuracy": round(float(correct[has_fault].sum()) / n_det, 4) if n_det else None,
        "missed": int((has_fault & ~st.detected).sum()),
        "false_alarms": int((~has_fault & st.detected).sum()),
        "early_alarms": int((has_fault & early).sum()),
        "fault_flights": nf,
        "no_fault_flights": total - nf,
        "recovered_fraction": round(float(recovered.sum()) / nf, 4) if nf else None,
        "recovery_failures": {
            "wrong_or_no_isolation": int((has_fault & ~correct).sum()),
            "far_from_recovery_point": int((has_fault & correct & (dist > 0.5)).sum()),
            "not_landed": int((has_fault & correct & ~plant.on_ground).sum()),
            "geofence_breach": int((has_fault & correct & breached).sum()),
            "hard_touchdown": int((has_fault & correct & (plant.touchdown_speed_mps > 0.5)).sum()),
        },
    }


def faults(n: int = 100, seed: int = 0, wind_mps: float = 1.0, progress: Progress = None) -> dict:
    """Rotor-fault detection, isolation and recovery, the paper's detector beside ours."""
    p = PlantParams()
    hover_frac = math.sqrt(p.net_accel_mps2 / (4 * p.cz)) / p.thrust_max_n
    out = {"detectors": {}}
    for i, name in enumerate(("paper", "beavis")):
        sub = None if progress is None else (lambda f, i=i: progress((i + f) / 2))
        out["detectors"][name] = _fault_batch(n, seed, wind_mps, name, sub)
    out.update({
        "n": n,
        "seed": seed,
        "wind_mps": wind_mps,
        "flight_s": FAULT_FLIGHT_S,
        "fault": "one random motor stops at a random time in [10, 40] s, half the flights hovering, half on a waypoint loop",
        "observability": (
            f"trim: the balloon is {p.net_weight_kg * 1000:.1f} g heavy, so hover runs all four motors "
            f"(~{100 * hover_frac:.0f}% thrust each) and the allocation keeps every running motor at or above "
            f"a floor; a cut motor always shows in the residuals"
        ),
        "recovered_means": "correct motor isolated, landed within 0.5 m of the recovery point, never outside the geofence, touchdown <= 0.5 m/s",
        "paper": {"detect_p90_s": 5.5},
    })
    return out
