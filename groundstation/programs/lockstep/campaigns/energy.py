"""`campaign energy`: how well the pre-flight estimate predicts a mission's flight time and
energy. Random waypoint missions are flown in lockstep (plant + flight core + the service's own
mission executor), and the energy is what the station itself would count (the same current
estimate from the motor commands)."""

from __future__ import annotations

import numpy as np

from groundstation.core.flight.params import FlightParams
from groundstation.core.mission.energy import EnergyProfile, estimate_mission, mission_features
from groundstation.core.mission.model import Mission
from groundstation.programs.lockstep.engine import Engine, Task
from groundstation.programs.lockstep.harness import fly_mission
from groundstation.programs.lockstep.scenario import percentile
from protocols.json_types import JsonObject


def random_mission(rng: np.random.Generator) -> Mission:
    """3..6 waypoints in the 4 m square, some with free heading, some duty-capped (the draws, in
    this order, are the campaign's: keep them)."""
    k = int(rng.integers(3, 7))
    wps = []
    for _ in range(k):
        heading = None if rng.random() < 0.3 else float(rng.choice([0.0, 90.0, 180.0, -90.0, rng.uniform(-180, 180)]))
        wps.append({"x": round(float(rng.uniform(-2, 2)), 2), "y": round(float(rng.uniform(-2, 2)), 2),
                    "z": round(float(rng.uniform(0.8, 2.0)), 2), "heading_deg": heading,
                    "hold_s": round(float(rng.uniform(0, 4)), 1), "speed_mps": round(float(rng.uniform(0.2, 0.7)), 2),
                    "duty_cap_pct": float(rng.choice([100.0, 100.0, 80.0, 60.0]))})
    return Mission.model_validate({"geofence": {"min": [-3, -3, 0], "max": [3, 3, 3]}, "recovery": [0, 0, 1.0],
                                   "waypoints": wps})


def _flown(mission: Mission, seed: int, profile: EnergyProfile, params: FlightParams | None) -> JsonObject:
    """One mission flown, beside its pre-flight estimate."""
    flown = fly_mission(mission, seed=seed, profile=profile, params=params)
    est = estimate_mission(mission, 100.0, profile=profile)
    actual = {"flight_time_s": flown.flight_time_s, "energy_mAh": flown.energy_mAh, "landed": flown.landed,
              "reached": len(flown.reached)}
    return {"actual": actual, "predicted_time_s": est.flight_time_s, "predicted_mAh": est.energy_mAh,
            "features": mission_features(mission, profile)}


def run(n: int = 8, seed: int = 0, wind_mps: float = 0.0, engine: Engine | None = None,
        profile: EnergyProfile | None = None, records: bool = False, params: FlightParams | None = None
        ) -> JsonObject:
    profile = profile or EnergyProfile()
    rng = np.random.default_rng(seed)
    missions = [random_mission(rng) for _ in range(n)]  # (drawn in order, one rng: as they always were)
    tasks = [Task(_flown, (m, seed + i, profile, params), 1, f"mission {i}") for i, m in enumerate(missions)]
    rows: list[JsonObject] = (engine or Engine()).map(tasks)
    t_err = np.array([abs(r["predicted_time_s"] / r["actual"]["flight_time_s"] - 1.0) for r in rows])
    e_err = np.array([abs(r["predicted_mAh"] / r["actual"]["energy_mAh"] - 1.0) for r in rows])
    out: JsonObject = {
        "n": n,
        "landed": int(sum(r["actual"]["landed"] for r in rows)),
        "time_error_p50": percentile(t_err, 50), "time_error_p90": percentile(t_err, 90),
        "energy_error_p50": percentile(e_err, 50), "energy_error_p90": percentile(e_err, 90),
        "time_errors": [round(float(v), 4) for v in t_err],
        "energy_errors": [round(float(v), 4) for v in e_err],  # per mission, for the report's CDF
        "mean_actual_mAh": round(float(np.mean([r["actual"]["energy_mAh"] for r in rows])), 2),
        "mean_predicted_mAh": round(float(np.mean([r["predicted_mAh"] for r in rows])), 2),
        "note": "relative errors of the pre-flight estimate against lockstep flights of random 3-6 waypoint missions, "
                "energy as the station counts it (from the motor commands)",
    }
    if records:
        out["records"] = rows
    return out
