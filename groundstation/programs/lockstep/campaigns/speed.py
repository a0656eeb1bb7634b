"""`campaign speed`: top speeds at full thrust along x, y and the diagonal, the yaw rate, and the
closed-loop recovery from a 50 deg/s spin."""

from __future__ import annotations

import math

import numpy as np

from firmware_bridge.params import PAPER_AXIS_SPEED_MPS, PAPER_PLANE_SPEED_MPS, PAPER_YAW_RATE_DPS, PlantParams
from firmware_bridge.plant import Plant
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.programs.lockstep.campaigns.common import HOVER_HEIGHT_M, gusty
from groundstation.programs.lockstep.engine import Engine, Task
from groundstation.programs.lockstep.harness import DT, lockstep
from groundstation.programs.lockstep.scenario import percentile, take_off_at


def run(n: int = 1, seed: int = 0, wind_mps: float = 0.0, engine: Engine | None = None,
        params: FlightParams | None = None) -> dict:
    """Top speeds at full thrust and the spin recovery, in one task."""
    return (engine or Engine()).map([Task(_flown, (n, seed, wind_mps, params), n + 4, "the speed flights")])[0]


def _flown(n: int, seed: int, wind_mps: float, params: FlightParams | None) -> dict:
    """Top speeds at full thrust (motors commanded directly, as the paper measured them) and the
    closed-loop recovery from a 50 deg/s spin."""
    p = PlantParams()
    full = 65535.0
    # +x: M3 + M4; +y: M2 + M3; diagonal: M3 alone; yaw: the q1 pair (M1 + M3, lateral cancels).
    pwm = np.array([[0, 0, full, full], [0, full, full, 0], [0, 0, full, 0], [full, 0, full, 0]])
    plant = Plant(4, seed=seed, start_pos=np.array([0.0, 0.0, 100.0]))  # high: the ground plays no part
    for _ in range(2000):
        plant.step(pwm, DT)
        plant.wz[2] = 0.0  # M3 alone also turns it: hold the diagonal's heading (as a yaw loop would)
    v = np.hypot(plant.vel[:, 0], plant.vel[:, 1])

    # Spin recovery: hovering with heading held, a 50 deg/s spin is imposed; recovered when the
    # yaw rate stays under 5 deg/s.
    m = max(n, 1)
    sp_plant = Plant(m, seed=seed + 1, wind=gusty(wind_mps))
    core = FlightCore(m, seed=seed + 2, params=params)
    t_kick = 12.0
    last_fast = np.full(m, t_kick)

    def hook(t: float, pl: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        if abs(t - t_kick) < 1e-9:
            pl.wz[:] = math.radians(50.0)
        if t > t_kick:
            last_fast[np.abs(pl.yaw_rate_dps) >= 5.0] = t

    lockstep(sp_plant, core, t_kick + 20.0, hook)
    passive = math.log(50.0 / 5.0) / p.yaw_drag_per_s
    return {
        "vx_max_mps": round(float(v[0]), 3),
        "vy_max_mps": round(float(v[1]), 3),
        "diag_max_mps": round(float(v[2]), 3),
        "plane_max_mps": round(float(v.max()), 3),
        "yaw_rate_max_dps": round(float(abs(plant.yaw_rate_dps[3])), 1),
        "spin_recovery_s": percentile(last_fast - t_kick, 90),
        "spin_passive_decay_s": round(passive, 2),
        "geometry": (
            "X mounting, each motor pushing its full thrust along a diagonal: two motors give sqrt(2) T "
            "along an axis, one gives T along a diagonal, so the axes are the fastest directions "
            "(diagonal = axis / sqrt(2)). Eq. 1 as printed gives each motor sqrt(2) T; the paper's "
            "measured ratio (diagonal 1.63 x axis) fits no geometry with symmetric drag, so the plant "
            "matches the headline 2.45 m/s as its fastest in-plane speed."
        ),
        "spin_recovery_means": "p90 over trials of the time until the yaw rate stays below 5 deg/s after a "
        "50 deg/s spin, heading held",
        "paper": {
            "vx_max_mps": PAPER_AXIS_SPEED_MPS,
            "vy_max_mps": PAPER_AXIS_SPEED_MPS,
            "diag_max_mps": PAPER_PLANE_SPEED_MPS,
            "plane_max_mps": PAPER_PLANE_SPEED_MPS,
            "yaw_rate_max_dps": PAPER_YAW_RATE_DPS,
            "spin_recovery_s": 8.0,
        },
    }
