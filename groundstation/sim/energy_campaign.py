"""`campaign energy`: how well the pre-flight estimate predicts a mission's flight time and
energy. Random waypoint missions are flown in lockstep (plant + flight core + the service's own
mission executor), and the energy is what the station itself would count (the same current
estimate from the motor commands)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from firmware_bridge.plant import Plant
from groundstation.control_loop import Command, apply_command
from groundstation.energy import EnergyProfile, estimate_mission, mission_features, motor_current_a
from groundstation.executor import MissionExecutor
from groundstation.flight.controller import Mode
from groundstation.flight.core import FlightCore
from groundstation.mission import Mission
from groundstation.sim.harness import DT
from groundstation.sim.scenario import CALIBRATE_S, percentile


def random_mission(rng: np.random.Generator) -> Mission:
    k = int(rng.integers(3, 7))
    wps = []
    for _ in range(k):
        heading = None if rng.random() < 0.3 else float(rng.choice([0.0, 90.0, 180.0, -90.0, rng.uniform(-180, 180)]))
        wps.append({"x": round(float(rng.uniform(-2, 2)), 2), "y": round(float(rng.uniform(-2, 2)), 2),
                    "z": round(float(rng.uniform(0.8, 2.0)), 2), "heading_deg": heading, "hold_s": round(float(rng.uniform(0, 4)), 1),
                    "speed_mps": round(float(rng.uniform(0.2, 0.7)), 2), "duty_cap_pct": float(rng.choice([100.0, 100.0, 80.0, 60.0]))})
    return Mission.model_validate({"geofence": {"min": [-3, -3, 0], "max": [3, 3, 3]}, "recovery": [0, 0, 1.0], "waypoints": wps})


def fly_lockstep(mission: Mission, seed: int, profile: EnergyProfile, timeout_s: float = 400.0) -> dict:
    """Fly one mission from the floor to touchdown; time and station-counted energy."""
    plant = Plant(1, seed=seed)
    core = FlightCore(1, seed=seed)
    ex = MissionExecutor(mission, None, (0.0, 0.0, 0.0))
    pwm = np.zeros((1, 4))
    t_start = t_land = None
    motor_as = 0.0
    landing = False
    for _ in range(int(timeout_s / DT)):
        sample = plant.step(pwm, DT)
        t = plant.t
        s = core.state
        pos = (float(s.x[0]), float(s.y[0]), float(s.z[0]))
        if t >= CALIBRATE_S:
            if t_start is None:
                t_start = t
            if not landing:
                cmd, _ = ex.tick(t, pos)
                if cmd is not None:
                    apply_command(core, 0, cmd)
                if ex.done:
                    landing = True
                    apply_command(core, 0, Command(Mode.DESCEND, pos, float(s.yaw[0])))
            elif plant.on_ground[0] and not core.controller.motors_on[0]:
                t_land = t
                break
        pwm = core.step(sample)
        if t_start is not None:
            motor_as += motor_current_a(pwm[0], profile) * DT
    flight_s = (t_land or plant.t) - (t_start or 0.0)
    return {"flight_time_s": flight_s, "energy_mAh": (motor_as + profile.base_current_a * flight_s) / 3.6,
            "landed": t_land is not None, "reached": len(ex.reached)}


def energy(n: int = 8, seed: int = 0, wind_mps: float = 0.0, progress: Callable[[float], None] | None = None,
           profile: EnergyProfile | None = None, records: bool = False) -> dict:
    profile = profile or EnergyProfile()
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        mission = random_mission(rng)
        actual = fly_lockstep(mission, seed + i, profile)
        est = estimate_mission(mission, 100.0, profile=profile)
        rows.append({"actual": actual, "predicted_time_s": est.flight_time_s, "predicted_mAh": est.energy_mAh,
                     "features": mission_features(mission, profile)})
        if progress is not None:
            progress((i + 1) / n)
    t_err = np.array([abs(r["predicted_time_s"] / r["actual"]["flight_time_s"] - 1.0) for r in rows])
    e_err = np.array([abs(r["predicted_mAh"] / r["actual"]["energy_mAh"] - 1.0) for r in rows])
    out = {
        "n": n,
        "landed": int(sum(r["actual"]["landed"] for r in rows)),
        "time_error_p50": percentile(t_err, 50), "time_error_p90": percentile(t_err, 90),
        "energy_error_p50": percentile(e_err, 50), "energy_error_p90": percentile(e_err, 90),
        "mean_actual_mAh": round(float(np.mean([r["actual"]["energy_mAh"] for r in rows])), 2),
        "mean_predicted_mAh": round(float(np.mean([r["predicted_mAh"] for r in rows])), 2),
        "note": "relative errors of the pre-flight estimate against lockstep flights of random 3-6 waypoint missions, "
                "energy as the station counts it (from the motor commands)",
    }
    if records:
        out["records"] = rows
    return out
