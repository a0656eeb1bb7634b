"""`campaign energy`: how well the pre-flight estimate predicts a mission's flight time and
energy. Random waypoint missions, and surveys of random blocks, are flown in lockstep (plant +
flight core + the service's own mission executor), and the energy is what the station itself
would count (the same current estimate from the motor commands). The surveys' blocks are drawn
from seeds the survey coefficients were not fitted on (`SURVEY_SEEDS_FROM`), and their estimate
knows the roofs as the station does from its world."""

from __future__ import annotations

from typing import Any

import numpy as np

from firmware_bridge.terrain import Terrains
from firmware_bridge.world import terrain
from groundstation.core.flight.params import FlightParams
from groundstation.core.mission.energy import EnergyProfile, estimate_mission, mission_features
from groundstation.core.mission.model import Mission
from groundstation.programs.lockstep.engine import Engine, Task, chunks
from groundstation.programs.lockstep.harness import fly_mission, fly_missions
from groundstation.programs.lockstep.scenario import percentile
from protocols.json_types import JsonObject
from protocols.world import outlines, random_world

SURVEY_SEEDS_FROM = 1000  # the surveys' blocks: random:1000+seed+i (the coefficients were fitted on 0-19)
SURVEYS_PER_TASK = 4
TARGET_ERROR = 0.10  # the pre-flight estimate within 10 % of the energy flown, surveys and waypoint missions alike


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


def _surveys(first: int, count: int, seed: int, profile: EnergyProfile, params: FlightParams | None
             ) -> list[JsonObject]:
    """Surveys first .. first + count - 1 (the thermal campaign's, over random:SURVEY_SEEDS_FROM+seed+i)
    flown side by side, each beside its pre-flight estimate over its block's roofs."""
    from groundstation.programs.lockstep.campaigns.thermal import survey_mission

    worlds = [random_world(SURVEY_SEEDS_FROM + seed + i) for i in range(first, first + count)]
    missions = [survey_mission(w) for w in worlds]
    runs = fly_missions(missions, seed=seed + SURVEY_SEEDS_FROM + first, profile=profile, params=params,
                        terrain=Terrains([terrain(w) for w in worlds]), timeout_s=1800.0)
    rows = []
    for w, m, flown in zip(worlds, missions, runs, strict=True):
        est = estimate_mission(m, 100.0, profile=profile, roofs=outlines(w))
        rows.append({"actual": {"flight_time_s": flown.flight_time_s, "energy_mAh": flown.energy_mAh,
                                "landed": flown.landed, "reached": len(flown.reached)},
                     "predicted_time_s": est.flight_time_s, "predicted_mAh": est.energy_mAh})
    return rows


def _errors(rows: list[JsonObject]) -> tuple[np.ndarray, np.ndarray]:
    """Each flight's relative error of the estimate: time, energy."""
    return (np.array([abs(r["predicted_time_s"] / r["actual"]["flight_time_s"] - 1.0) for r in rows]),
            np.array([abs(r["predicted_mAh"] / r["actual"]["energy_mAh"] - 1.0) for r in rows]))


def run(n: int = 8, seed: int = 0, wind_mps: float = 0.0, engine: Engine | None = None,
        profile: EnergyProfile | None = None, records: bool = False, params: FlightParams | None = None
        ) -> JsonObject:
    """`n` random waypoint missions (a task each) and `n` surveys of random blocks."""
    profile = profile or EnergyProfile()
    rng = np.random.default_rng(seed)
    missions = [random_mission(rng) for _ in range(n)]  # (drawn in order, one rng: as they always were)
    tasks: list[Task[Any]] = [Task(_flown, (m, seed + i, profile, params), 1, f"mission {i}")
                              for i, m in enumerate(missions)]
    tasks += [Task(_surveys, (j * SURVEYS_PER_TASK, c, seed, profile, params), c,
                   f"surveys {j * SURVEYS_PER_TASK}..{j * SURVEYS_PER_TASK + c - 1}")
              for j, c in chunks(n, SURVEYS_PER_TASK)]
    done = (engine or Engine()).map(tasks)
    rows: list[JsonObject] = done[:n]
    surveys: list[JsonObject] = [r for batch in done[n:] for r in batch]
    t_err, e_err = _errors(rows)
    st_err, se_err = _errors(surveys)
    worst = float(max(e_err.max(initial=0.0), se_err.max(initial=0.0)))
    out: JsonObject = {
        "n": n,
        "landed": int(sum(r["actual"]["landed"] for r in rows)),
        "time_error_p50": percentile(t_err, 50), "time_error_p90": percentile(t_err, 90),
        "energy_error_p50": percentile(e_err, 50), "energy_error_p90": percentile(e_err, 90),
        "time_errors": [round(float(v), 4) for v in t_err],
        "energy_errors": [round(float(v), 4) for v in e_err],  # per mission, for the report's CDF
        "mean_actual_mAh": round(float(np.mean([r["actual"]["energy_mAh"] for r in rows])), 2),
        "mean_predicted_mAh": round(float(np.mean([r["predicted_mAh"] for r in rows])), 2),
        "surveys": len(surveys),
        "survey_time_error_p50": percentile(st_err, 50), "survey_time_error_p90": percentile(st_err, 90),
        "survey_energy_error_p50": percentile(se_err, 50), "survey_energy_error_p90": percentile(se_err, 90),
        "survey_energy_error_max": round(float(se_err.max(initial=0.0)), 4),
        "survey_energy_errors": [round(float(v), 4) for v in se_err],
        "mean_actual_survey_mAh": round(float(np.mean([r["actual"]["energy_mAh"] for r in surveys])), 2)
        if surveys else None,
        "mean_predicted_survey_mAh": round(float(np.mean([r["predicted_mAh"] for r in surveys])), 2)
        if surveys else None,
        "energy_error_max": round(worst, 4), "target_error": TARGET_ERROR, "met": worst <= TARGET_ERROR,
        "note": "relative errors of the pre-flight estimate against lockstep flights of random 3-6 waypoint missions, "
                "and of surveys of random blocks (their roofs known to the estimate), energy as the station counts "
                "it (from the motor commands)",
    }
    if records:
        out["records"] = rows
        out["survey_records"] = surveys
    return out
