"""`campaign thermal`: the paper's rooftop thermal survey (Sec. 6.1) flown in lockstep over random
blocks (or the built-in one), each survey's map and roofs made by the station's own mapper and
held against the world's truth: coverage of the roofs, the map's error, the leaks found, the
roofs found in the height map and their areas, the survey's pace and energy beside its
pre-flight estimate; with the paper's altitude step (1.75 m -> 0.75 m) from `altitude-step`.

With `vehicles` above one, each block is also surveyed by that many vehicles at once, the survey
split as the station splits a fleet survey (core/mission/fleet_survey.py: strips of equal flying
time, begun together), all their frames into one map: the block's survey time against one
vehicle's, and the merged map's figures beside the single vehicle's."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from firmware_bridge.world import terrain
from groundstation.core.flight.params import FlightParams
from groundstation.core.mapping.mapper import SurveyMapper
from groundstation.core.mapping.roofs import RoofMatch, against_world
from groundstation.core.mission.energy import estimate_mission
from groundstation.core.mission.fleet_survey import part_missions, synchronised
from groundstation.core.mission.model import Mission
from groundstation.core.vehicles import VEHICLES_MAX, homes
from groundstation.programs.lockstep.campaigns import altitude_step
from groundstation.programs.lockstep.campaigns.common import gusty
from groundstation.programs.lockstep.engine import Engine, Task, chunk_seed, chunks
from groundstation.programs.lockstep.scenario import percentile
from groundstation.programs.lockstep.survey_flight import SurveyRun, fly_surveys
from protocols.json_types import JsonObject
from protocols.world import World, block, covers, outlines, random_world

# Held above whatever is below, and so, over the ground, this high: above the tallest roof (1.2 m)
# with room to spare. The ToF looks straight down: at a lower separation the vehicle would fly
# into the side of a roof taller than it (in the first runs, at 0.75 m, it did).
SEPARATION_M = 1.5
SPEED_MPS = 0.5
MARGIN_M = 0.3  # the polygon round the block's roofs
LEAK_NEAR_M = 0.1  # a warm region whose centre is this near a leak's patch found it
EDGE_CELLS = 3  # "away from an edge": this many cells (15 cm, a pixel's footprint at 1.5 m) clear of it
STEP_TRIALS = 50
PAPER = {"altitude_step_p90_s": 2.1, "sensor_accuracy_c": 1.0}
TARGETS = {"altitude_step_p90_s": 2.1, "altitude_step_recovered_pct": 100.0, "coverage_pct": 95.0, "map_rmse_c": 1.0,
           "leak_recall": 0.9, "leak_precision": 0.9, "roof_area_error_pct": 10.0}

DEFINITIONS = {
    "coverage_pct": "the share of the survey's polygon imaged (the worst survey)",
    "roof_coverage_pct": "the share of the roof cells inside the polygon imaged (the worst survey)",
    "map_rmse_c": "the map against the truth over every imaged roof cell, edges and leaks included (the worst survey)",
    "roof_area_error_pct": "the median over the surveyed roofs of the found area's error, a roof not found 100 %",
    "altitude_step_p90_s": "over every step trial, at the room's draughts; null when more than a tenth never came back",
}


def survey_mission(world: World) -> Mission:
    """A survey of the block: the roofs' bounding box and a margin, after a climb above the start."""
    pts = np.array([c for r in world.roofs for c in r.corners()])
    (x0, y0), (x1, y1) = pts.min(axis=0) - MARGIN_M, pts.max(axis=0) + MARGIN_M
    (wx0, wy0), (wx1, wy1) = world.walls.min, world.walls.max
    x0, y0, x1, y1 = max(x0, wx0), max(y0, wy0), min(x1, wx1), min(y1, wy1)
    return Mission.model_validate({
        "name": "thermal survey", "geofence": {"min": [wx0, wy0, 0.0], "max": [wx1, wy1, world.walls.height_m]},
        "recovery": [0.0, 0.0, 1.0], "waypoints": [{"x": 0.0, "y": 0.0, "z": 0.8}], "on_complete": "land",
        "surveys": [{"polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "separation_m": SEPARATION_M,
                     "speed_mps": SPEED_MPS, "after_waypoint": 1}]})


def _truth(world: World, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The top surface's temperature at each cell, and which cells are roof."""
    temp, roof = np.full(xs.shape, world.ground_c), np.zeros(xs.shape, bool)
    for b in terrain(world).boxes:
        temp = np.where(b.covers(xs, ys), world.ground_c if b.temp_c is None else b.temp_c, temp)
    for r in world.roofs:
        roof |= r.covers(xs, ys)
    return temp, roof


def map_figures(temp: np.ndarray, temp_true: np.ndarray, roof: np.ndarray, inside: np.ndarray) -> JsonObject:
    """The map against the truth, cell by cell (NaN in `temp`: not imaged): the share of the
    survey's polygon imaged, the share of its roof cells imaged, and the map's error over every
    imaged roof cell and over those a pixel's footprint from any edge (roof or leak)."""
    seen = np.isfinite(temp)
    imaged = roof & inside & seen
    flat = (np.abs(np.diff(temp_true, axis=0, prepend=temp_true[:1]))
            + np.abs(np.diff(temp_true, axis=1, prepend=temp_true[:, :1])) == 0)
    uniform = cv2.erode(flat.astype(np.uint8),
                        np.ones((2 * EDGE_CELLS + 1, 2 * EDGE_CELLS + 1), np.uint8)).astype(bool) & imaged

    def rmse(cells: np.ndarray) -> float:
        return float(np.sqrt(np.mean((temp - temp_true)[cells] ** 2))) if cells.any() else math.nan

    return {
        "coverage_pct": 100.0 * float((inside & seen).sum() / max(inside.sum(), 1)),
        "roof_coverage_pct": 100.0 * float(imaged.sum() / max((roof & inside).sum(), 1)),
        "map_rmse_c": rmse(imaged), "map_rmse_away_from_edges_c": rmse(uniform),
    }


def leak_figures(leaks: list[tuple[float, float, float]], regions: list[tuple[float, float]]) -> JsonObject:
    """Leaks (x, y, half side) found by the warm regions (x, y) whose centres lie near their patch,
    and the regions that lie near a leak."""
    near = [[abs(wx - x) <= h + LEAK_NEAR_M and abs(wy - y) <= h + LEAK_NEAR_M for x, y, h in leaks]
            for wx, wy in regions]
    return {"leaks": len(leaks), "leaks_found": sum(any(n[i] for n in near) for i in range(len(leaks))),
            "regions": len(regions), "regions_on_a_leak": sum(any(n) for n in near)}


def area_errors_pct(matches: list[RoofMatch]) -> list[float]:
    """Each surveyed roof's area error, a roof not found counted as wholly wrong (100 %)."""
    return [100.0 if x.area_error_pct is None else abs(x.area_error_pct) for x in matches]


def score(world: World, mission: Mission, flown: SurveyRun) -> JsonObject:
    """One survey's figures against the world's truth."""
    return score_map(world, mission, flown.mapper, flown.run.flight_time_s, flown.run.energy_mAh)


def score_map(world: World, mission: Mission, m: SurveyMapper, flight_s: float, energy_mAh: float) -> JsonObject:
    """A survey's map against the world's truth, with how long it took and what it drew."""
    xs, ys = m.grid.centres()
    inside = covers(mission.surveys[0].polygon, xs, ys)
    temp_true, roof = _truth(world, xs, ys)
    found = m.roofs()
    matches = against_world(found, m.grid, [(o.name, o.corners) for o in outlines(world)], inside)
    leaks = [(lk.x, lk.y, lk.size_m / 2.0) for r in world.roofs for lk in r.leaks]
    return {
        **map_figures(m.thermal.mean_c(), temp_true, roof, inside),
        **leak_figures(leaks, [(w.x_m, w.y_m) for r in found.roofs for w in r.warm_regions]),
        "roofs": len(matches), "roofs_found": sum(x.found is not None for x in matches),
        "area_errors_pct": area_errors_pct(matches),
        "roof_m2": float((roof & inside).sum() * m.grid.cell_area_m2), "flight_s": flight_s,
        "energy_mAh": energy_mAh,
        "predicted_mAh": estimate_mission(mission, 100.0, roofs=outlines(world)).energy_mAh,
    }


SURVEYS_PER_TASK = 5  # surveys of different blocks flown side by side in one batch, a task each


def _surveys(first: int, count: int, seed: int, batch_seed: int, wind_mps: float, world: str,
             params: FlightParams | None) -> list[JsonObject]:
    """Surveys first .. first + count - 1 flown side by side (survey i over `random:SEED+i`), scored."""
    worlds = [block() if world == "block" else random_world(seed + i) for i in range(first, first + count)]
    missions = [survey_mission(w) for w in worlds]
    flown = fly_surveys(missions, worlds, seed=batch_seed, wind=gusty(wind_mps), params=params)
    return [score(w, m, f) for w, m, f in zip(worlds, missions, flown, strict=True)]


def _fleet_surveys(first: int, count: int, seed: int, batch_seed: int, wind_mps: float, world: str,
                   params: FlightParams | None, vehicles: int) -> list[JsonObject]:
    """Surveys first .. first + count - 1 (as `_surveys`), each flown by `vehicles` at once in
    parts into one map, every part of every survey side by side in one batch, scored."""
    worlds = [block() if world == "block" else random_world(seed + i) for i in range(first, first + count)]
    wholes = [survey_mission(w) for w in worlds]
    missions: list[Mission] = []
    places: list[tuple[float, float]] = []
    for w, whole in zip(worlds, wholes, strict=True):
        stands = {f"b{k + 1}": h for k, h in enumerate(homes((0.0, 0.0), vehicles, w))}
        parts = synchronised(part_missions(whole, "campaign", list(stands.items())),
                             {v: (x, y, 0.0) for v, (x, y) in stands.items()}, roofs=outlines(w))
        missions += parts
        places += [stands[p.part_of.vehicle] for p in parts if p.part_of is not None]
    mappers = [m for m in (SurveyMapper.for_mission(whole) for whole in wholes) if m is not None]
    flown = fly_surveys(missions, [w for w in worlds for _ in range(vehicles)], seed=batch_seed, wind=gusty(wind_mps),
                        params=params, mappers=[m for m in mappers for _ in range(vehicles)], homes=places)
    out = []
    for i, (w, whole, mapper) in enumerate(zip(worlds, wholes, mappers, strict=True)):
        runs = [f.run for f in flown[i * vehicles:(i + 1) * vehicles]]
        out.append(score_map(w, whole, mapper, max(r.flight_time_s for r in runs), sum(r.energy_mAh for r in runs)))
    return out


def run(n: int = 1, seed: int = 0, wind_mps: float = 0.0, engine: Engine | None = None,
        world: str = "random", params: FlightParams | None = None, vehicles: int = 1) -> JsonObject:
    """`n` surveys, each over `random:SEED+i` (or the built-in `block` each time), SURVEYS_PER_TASK
    to a batch and a task, and the altitude step beside them; with `vehicles` above one, each also
    flown by that many vehicles at once (`fleet` in the result)."""
    if world not in ("random", "block"):
        raise ValueError(f"--world takes random or block for a campaign, got {world!r}")
    if not 1 <= vehicles <= VEHICLES_MAX:
        raise ValueError(f"--vehicles takes 1..{VEHICLES_MAX}, not {vehicles}")
    jobs = [(_surveys, ())] + ([(_fleet_surveys, (vehicles,))] if vehicles > 1 else [])
    tasks: list[Task[Any]] = [
        Task(fn, (j * SURVEYS_PER_TASK, c, seed, chunk_seed(seed, j), wind_mps, world, params, *more), c,
             f"{'fleet ' if more else ''}surveys {j * SURVEYS_PER_TASK}..{j * SURVEYS_PER_TASK + c - 1}")
        for fn, more in jobs for j, c in chunks(n, SURVEYS_PER_TASK)]
    step_wind = max(wind_mps, altitude_step.STEP_WIND_MPS)  # (never the calm a survey campaign defaults to)
    tasks.append(Task(altitude_step.step_response, (STEP_TRIALS, seed, step_wind, params), 1, "the altitude step"))
    *batches, step = (engine or Engine()).map(tasks)
    half = len(chunks(n, SURVEYS_PER_TASK))
    single = [t for b in batches[:half] for t in b]
    out = _summary(single, step, n, seed, wind_mps, world)
    if vehicles > 1:
        fleet = [t for b in batches[half:] for t in b]
        alone, together = sum(t["flight_s"] for t in single) / n, sum(t["flight_s"] for t in fleet) / n
        out["fleet"] = {
            "vehicles": vehicles, "survey_s": round(together, 1), "single_vehicle_survey_s": round(alone, 1),
            "speedup": round(alone / together, 2), **_map_summary(fleet),
            "energy_mAh_per_survey": round(sum(t["energy_mAh"] for t in fleet) / n, 1),
            "trials": [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in t.items()} for t in fleet],
            "definitions": {"survey_s": "take-off to the last vehicle's touchdown, the mean over the blocks",
                            "speedup": "single_vehicle_survey_s / survey_s"}}
    return out


def _map_summary(trials: list[JsonObject]) -> JsonObject:
    """The maps' figures over the trials (the worst survey's, or the median roof's)."""
    leaks, regions = sum(t["leaks"] for t in trials), sum(t["regions"] for t in trials)
    errors = np.array([e for t in trials for e in t["area_errors_pct"]])
    return {
        "coverage_pct": round(min(t["coverage_pct"] for t in trials), 1),
        "map_rmse_c": round(max(t["map_rmse_c"] for t in trials), 3),
        "map_rmse_away_from_edges_c": round(max(t["map_rmse_away_from_edges_c"] for t in trials), 3),
        "leak_recall": round(sum(t["leaks_found"] for t in trials) / leaks, 3) if leaks else None,
        "leak_precision": round(sum(t["regions_on_a_leak"] for t in trials) / regions, 3) if regions else None,
        "roof_coverage_pct": round(min(t["roof_coverage_pct"] for t in trials), 1),
        "roof_area_error_pct": percentile(errors, 50),
        "roofs_found_pct": round(100.0 * sum(t["roofs_found"] for t in trials) / sum(t["roofs"] for t in trials), 1),
    }


def _summary(trials: list[JsonObject], step: JsonObject, n: int, seed: int, wind_mps: float,
             world: str) -> JsonObject:
    roof_m2, flight_s = sum(t["roof_m2"] for t in trials), sum(t["flight_s"] for t in trials)
    out = {
        "altitude_step_p90_s": step["response_p90_s"],
        "altitude_step_recovered_pct": step["recovered_pct"], "altitude_step_wind_mps": step["wind_mps"],
        **_map_summary(trials),
        "minutes_per_100_m2": round(flight_s / 60.0 / roof_m2 * 100.0, 2),
        "energy_mAh_per_survey": round(sum(t["energy_mAh"] for t in trials) / n, 1),
        "predicted_mAh_per_survey": round(sum(t["predicted_mAh"] for t in trials) / n, 1),
        "n": n, "seed": seed, "wind_mps": wind_mps, "world": world,
        "trials": [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in t.items()} for t in trials],
        "paper": PAPER, "targets": TARGETS, "definitions": DEFINITIONS,
    }
    at_least = ("altitude_step_recovered_pct", "coverage_pct", "leak_recall", "leak_precision")
    out["met"] = {k: out[k] is not None and (out[k] >= v if k in at_least else out[k] <= v)
                  for k, v in TARGETS.items()}
    return out
