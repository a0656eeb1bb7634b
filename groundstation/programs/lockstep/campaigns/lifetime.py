"""`campaign lifetime`: flight minutes on one battery for duty-cycle caps 0..100 %, heading held and
free, beside a 29.1 g Crazyflie 2.1 on the same battery."""

from __future__ import annotations

import math

import numpy as np

from firmware_bridge.atmosphere import G0
from firmware_bridge.battery import LipoCell
from firmware_bridge.params import PlantParams
from firmware_bridge.plant import Plant
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.programs.lockstep.campaigns.common import HOVER_HEIGHT_M, gusty
from groundstation.programs.lockstep.engine import Engine, Task
from groundstation.programs.lockstep.harness import lockstep
from groundstation.programs.lockstep.scenario import Patrol, take_off_at

LIFETIME_CAPS_PCT = (0, 25, 50, 75, 100)
PATROL_SPEED_MPS = 0.4
CRAZYFLIE_MASS_KG = 0.0291
LIFETIME_NET_WEIGHT_KG = 0.0001  # endurance flights are trimmed as close to neutral as the ballast allows
PAPER_LIFETIME_MIN = {
    "heading": {"100": 16.7, "25": 60.2},
    "free_heading": {"100": 22.7, "25": 81.6},
    "crazyflie_min": 6.6,
}


def discharge_minutes(current_a: float, p: PlantParams, soc: float = 1.0) -> float:
    """Minutes until the loaded cell voltage falls to the critical level at a steady current."""
    battery = LipoCell(p, 1, soc)
    draw = np.array([current_a])
    t, dt = 0.0, 1.0
    while t < 48 * 3600.0:
        battery.step(draw, dt)
        t += dt
        if battery.voltage_v[0] <= p.critical_voltage_v or battery.soc[0] <= 0.0:
            break
    return t / 60.0


def crazyflie_current_a(p: PlantParams) -> float:
    """A 29.1 g Crazyflie 2.1 hovering on the same motors: each motor lifts a quarter of its weight."""
    frac = math.sqrt(CRAZYFLIE_MASS_KG * G0 / 4.0 / p.thrust_max_n)  # PWM (and RPM) fraction
    return 4.0 * p.motor_current_full_a * frac**3 + p.electronics_current_a + p.radio_current_a


def run(n: int = 1, seed: int = 0, wind_mps: float = 0.0, engine: Engine | None = None,
        window_s: float = 120.0, params: FlightParams | None = None) -> dict:
    """`_flown`, in one task."""
    return (engine or Engine()).map([Task(_flown, (seed, wind_mps, window_s, params), 2 * len(LIFETIME_CAPS_PCT),
                                          "the lifetime flights")])[0]


def _flown(seed: int, wind_mps: float, window_s: float, params: FlightParams | None) -> dict:
    """Flight minutes on one battery for duty-cycle caps 0..100 %, heading held or free, flying a
    diagonal patrol at 0.8 m/s; beside them a Crazyflie 2.1 on the same battery.

    The consumption of each configuration is measured over `window_s` of full simulation (plant,
    flight core, duty gating, the battery's own current model); the battery is then discharged
    at that mean current to the critical voltage.
    """
    p = PlantParams().with_(net_weight_kg=LIFETIME_NET_WEIGHT_KG)
    caps = np.array(LIFETIME_CAPS_PCT * 2, dtype=float) / 100.0
    free = np.repeat([False, True], len(LIFETIME_CAPS_PCT))
    k = len(caps)
    plant = Plant(k, p, seed=seed, wind=gusty(wind_mps))
    # No motors ever and no heading to hold: the station drops telemetry to 1 Hz.
    plant.radio_active = (caps > 0) | ~free
    core = FlightCore(k, seed=seed + 1, params=params)
    wp = np.tile(np.array([[[-2.0, -2.0, HOVER_HEIGHT_M], [2.0, 2.0, HOVER_HEIGHT_M]]]), (k, 1, 1))
    patrol = Patrol(
        core, wp, np.zeros(k, bool), start_s=6.0, speed_mps=PATROL_SPEED_MPS, heading_free=free, duty_cap=1.0
    )
    t_measure = 10.0
    used_before = np.zeros(k)

    def hook(t: float, pl: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        if abs(t - t_measure) < 1e-9:
            used_before[:] = pl.battery.used_ah
            c.setpoints.duty_cap[:] = caps  # duty-cycle caps from here on, after a full-power take-off

    lockstep(plant, core, t_measure + window_s, hook)
    mean_a = (plant.battery.used_ah - used_before) * 3600.0 / window_s
    minutes = [round(discharge_minutes(float(i), p), 1) for i in mean_a]
    labels = [str(c) for c in LIFETIME_CAPS_PCT]
    half = len(labels)
    cf_min = round(discharge_minutes(crazyflie_current_a(p), p), 1)
    heading = dict(zip(labels, minutes[:half], strict=False))
    free_heading = dict(zip(labels, minutes[half:], strict=False))
    return {
        "heading": heading,
        "free_heading": free_heading,
        "crazyflie_min": cf_min,
        "mean_current_ma": {
            "heading": dict(zip(labels, np.round(mean_a[:half] * 1000, 1).tolist(), strict=False)),
            "free_heading": dict(zip(labels, np.round(mean_a[half:] * 1000, 1).tolist(), strict=False)),
        },
        "patrol_laps": {
            "heading": dict(zip(labels, patrol.laps[:half].tolist(), strict=False)),
            "free_heading": dict(zip(labels, patrol.laps[half:].tolist(), strict=False)),
        },
        "workload": f"diagonal patrol (-2,-2) <-> (2,2) at {PATROL_SPEED_MPS} m/s and 1.5 m, motors gated to the cap "
        f"in 2 s windows; consumption measured over {window_s:.0f} s, then the battery discharged to "
        f"{p.critical_voltage_v} V at that current",
        "ratio_vs_crazyflie": {
            "heading_100": round(heading["100"] / cf_min, 2),
            "free_heading_25": round(free_heading["25"] / cf_min, 2),
        },
        "paper": {**PAPER_LIFETIME_MIN, "heading_0_min_over": 120, "free_heading_0_min_over": 120},
    }
