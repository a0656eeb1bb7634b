"""`campaign tracking`: the paper's people tracking (Sec. 6.1, Fig. 14) flown in lockstep: a person
walks 20 m at 1 m/s (trial 0: the paper's straight walk, away and across; later trials: the
`SCENES` in turn, a random walk, a second person crossing, a garden wall, a turn and a stop, a
dimming light), the emulated AI-deck's frames rendered from the true pose, the station's own HOG detector,
tracker and follow law on them. The headline errors are the true person's: the centre of the box
the renderer drew them in from the frame's, as a share of the frame's width (lateral) and height,
over every frame of every walk, a frame the person is not in counted as a 100 % error. Beside
them, the errors as the paper measures them: the detected box's centre, over the frames the
detector found the person in (which flatters: the frames it missed, often the hardest, are left
out). Beside both, the same
flights with the renderer's own boxes for a detector (the ideal one), and the detector's recall on
the rendered frames beside its recall on real photographs (Debian's opencv-doc, labelled by hand).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_bridge.people import Person, Walk, person_like, random_walk, straight_walk
from firmware_bridge.terrain import Box
from groundstation.core.flight.params import FlightParams
from groundstation.core.tracking.detector import HogDetector, recall
from groundstation.core.tracking.photos import PhotosMissing, on_photos, photo_dir
from groundstation.programs.lockstep.engine import Engine, Task
from groundstation.programs.lockstep.scenario import CALIBRATE_S, percentile
from groundstation.programs.lockstep.tracking_flight import CLIMB_S, TrackingFlight, fly_tracking
from protocols.json_types import JsonObject
from protocols.world import Walls, World

WALK_M, WALK_MPS = 20.0, 1.0
START_M = 2.5  # the person's start, ahead of the vehicle
ACROSS_RAD = math.radians(40.0)  # the paper's walk: away from the vehicle, and across its view at this angle
WORLD = World(walls=Walls(min=(-8.0, -14.0), max=(30.0, 14.0), height_m=4.0))
PAPER = {"lateral_error_p90_pct": 12.5, "height_error_p90_pct": 21.0, "success_pct": 80.0}
TARGETS = {"lateral_error_truth_p90_pct": 10.0, "height_error_truth_p90_pct": 15.0}
MISSED_PCT = 100.0  # the truth's error of a frame the person is not in
DEFINITIONS = {
    "lateral_error_truth_p90_pct": "the headline: the true person's box centre from the frame's centre, as a share "
    "of its width, over every frame of the walks; a frame without the person counts 100 %",
    "height_error_truth_p90_pct": "the same, up and down, as a share of the frame's height",
    "lateral_error_p90_pct": "the paper's definition: the detected box's centre, over the frames with a detection "
    "of the tracked person only",
    "height_error_p90_pct": "the paper's definition, up and down",
    "missed_frames_pct": "frames of the walks the person is not in at all",
    "track_lost_count": "the track ended, or went over to another person (an identity switch), counted each time",
    "success_pct": "walks tracked to their end: the person in view 90 % of the walk, the track never lost",
}
SEEN_FOR_RECALL = 0.8  # a rendered person counts for the recall when this much of them shows


SCENES = ("random", "crossing", "hidden", "turn_and_stop", "dimming")  # trial 0 is the paper's walk, then these in turn
CROSS_AHEAD_S = 7.0  # into the walk, a second person crosses the line of sight ...
CROSS_BEHIND_M = 1.0  # ... this far in front of the target, from this far to one side
CROSS_FROM_M = 4.0
WALL_TOP_M = 0.7  # a garden wall: the target's legs behind it


@dataclass(frozen=True)
class Scene:
    """What one walk is flown through: its people (the target is person 1), the walls in view,
    and the room's light over time."""

    name: str
    people: list[Person]
    boxes: tuple[Box, ...] = ()
    dim_to: float = 1.0  # the light at the walk's end (1: steady), from 1 at its start

    def light(self, t: float) -> float:
        start = CALIBRATE_S + CLIMB_S
        return 1.0 - (1.0 - self.dim_to) * min(max((t - start) / (WALK_M / WALK_MPS), 0.0), 1.0)


def scene_of(trial: int, seed: int) -> Scene:
    """Trial 0: the paper's walk. Then, in turn: a random walk; a walk away with a second person
    crossing between it and the vehicle; a walk across the view behind a garden wall, then away; a
    walk that turns back towards the camera and stops; a random walk as the light dims to a third."""
    rng = np.random.default_rng([seed, trial, 77])
    walk_start = CALIBRATE_S + CLIMB_S
    if trial == 0:
        return Scene("paper", [person_like(1, straight_walk((START_M, 0.0), ACROSS_RAD, WALK_M, WALK_MPS, walk_start),
                                           rng)])
    name = SCENES[(trial - 1) % len(SCENES)]
    if name in ("random", "dimming"):
        walk = random_walk(rng, (1.0, -6.0), (20.0, 6.0), legs=6, speed_mps=WALK_MPS, start_s=walk_start)
        first = (START_M, float(rng.uniform(-1.0, 1.0)))
        walk = Walk((first, *walk.corners), walk.speed_mps, walk.start_s)
        return Scene(name, [person_like(1, walk, rng)], dim_to=0.35 if name == "dimming" else 1.0)
    if name == "crossing":
        heading = float(rng.uniform(-0.3, 0.3))
        target = person_like(1, straight_walk((START_M, 0.0), heading, WALK_M, WALK_MPS, walk_start), rng)
        ahead = (START_M + (CROSS_AHEAD_S * WALK_MPS - CROSS_BEHIND_M) * math.cos(heading),
                 (CROSS_AHEAD_S * WALK_MPS - CROSS_BEHIND_M) * math.sin(heading))
        side = float(rng.choice([-1.0, 1.0]))
        across = heading + side * math.pi / 2.0
        start = (ahead[0] - CROSS_FROM_M * math.cos(across), ahead[1] - CROSS_FROM_M * math.sin(across))
        crosser = person_like(2, straight_walk(start, across, 2 * CROSS_FROM_M, WALK_MPS,
                                               walk_start + CROSS_AHEAD_S - CROSS_FROM_M / WALK_MPS), rng)
        return Scene(name, [target, crosser])
    if name == "hidden":
        side = float(rng.choice([-1.0, 1.0]))
        x = START_M + float(rng.uniform(0.5, 1.5))
        walk = Walk(((x, -side * 2.0), (x, side * 10.0), (x + 8.0, side * 10.0)), WALK_MPS, walk_start)  # (in the room)
        wall = Box(x - 0.9, x - 0.7, -3.0, 3.0, WALL_TOP_M)  # between the vehicle and the walk's first 5 m
        return Scene(name, [person_like(1, walk, rng)], (wall,))
    out = float(rng.uniform(6.0, 10.0))  # turn_and_stop: away, back towards the camera at an angle, then standing
    back = (START_M + out - 2.0, float(rng.choice([-2.0, 2.0])))
    return Scene(name, [person_like(1, Walk(((START_M, 0.0), (START_M + out, 0.0), back), WALK_MPS, walk_start), rng)])


def _fly(trial: int, seed: int, ideal: bool, params: FlightParams | None) -> TrackingFlight:
    scene = scene_of(trial, seed)
    return fly_tracking(scene.people, 1, WALK_M / WALK_MPS, WORLD, seed=seed + trial, ideal=ideal,
                        params=params, boxes=scene.boxes, light=scene.light)


def figures(flights: list[TrackingFlight]) -> JsonObject:
    frames = [f for fl in flights for f in fl.frames]
    lateral = [100 * abs(f.lateral) for f in frames if f.lateral is not None]
    height = [100 * abs(f.height) for f in frames if f.height is not None]
    true_lat = [MISSED_PCT if f.true_lateral is None else 100 * abs(f.true_lateral) for f in frames]
    true_h = [MISSED_PCT if f.true_height is None else 100 * abs(f.true_height) for f in frames]
    latency = [f.frame_to_command_ms for f in frames if f.frame_to_command_ms is not None]
    ms = [f.detector_ms for f in frames]

    def p(values: list[float], q: float) -> float | None:
        value = percentile(np.asarray(values, dtype=float), q) if values else None
        return None if value is None else round(value, 2)

    return {
        "lateral_error_p90_pct": p(lateral, 90), "height_error_p90_pct": p(height, 90),
        "lateral_error_truth_p90_pct": p(true_lat, 90), "height_error_truth_p90_pct": p(true_h, 90),
        "measured_frames_pct": round(100 * len(lateral) / max(1, len(frames)), 1),
        "missed_frames_pct": round(100 * sum(f.true_lateral is None for f in frames) / max(1, len(frames)), 1),
        "target_in_view_pct": round(100 * sum(f.in_view for f in frames) / max(1, len(frames)), 1),
        "track_lost_count": sum(fl.lost_count for fl in flights),
        "identity_switches": sum(fl.switches for fl in flights),
        "success_pct": round(100 * sum(_succeeded(fl) for fl in flights) / len(flights), 1),
        "final_distance_m": [round(fl.final_distance_m, 2) for fl in flights],
        "detector_ms_p50": p(ms, 50), "detector_ms_p95": p(ms, 95), "frame_to_command_ms_p95": p(latency, 95),
        "lateral_error_cdf_pct": _cdf(lateral), "height_error_cdf_pct": _cdf(height),
    }


def _succeeded(flight: TrackingFlight) -> bool:
    """The walk tracked to its end: the person in view for 90 % of it, the track never lost."""
    shown = sum(f.in_view for f in flight.frames) / max(1, len(flight.frames))
    return shown >= 0.9 and flight.lost_count == 0


def _cdf(values: list[float]) -> list[list[float]]:
    """Twenty points of the errors' CDF: [error %, share]."""
    if not values:
        return []
    v = np.sort(values)
    idx = np.linspace(0, len(v) - 1, 20).round().astype(int)
    return [[round(float(v[i]), 2), round((i + 1) / len(v), 3)] for i in idx]


def _recall_rendered(flights: list[TrackingFlight]) -> float | None:
    found, boxes = [], []
    for f in (f for fl in flights for f in fl.frames):
        if f.seen is not None and f.seen.visible_fraction >= SEEN_FOR_RECALL:
            found.append(f.detections)
            boxes.append([f.seen.box])
    value = recall(found, boxes)
    return None if math.isnan(value) else round(value, 3)


def _recall_photos(photos: str | None) -> tuple[float | None, str]:
    try:
        directory = photo_dir(photos)
    except PhotosMissing as exc:
        return None, str(exc)
    return round(on_photos(HogDetector(), directory)[0], 3), str(directory)


def run(n: int = 1, seed: int = 0, wind_mps: float = 0.0, engine: Engine | None = None,
        photos: str | None = None, params: FlightParams | None = None) -> JsonObject:
    """`n` walks tracked with our detector, and the same walks with the ideal one: a task each."""
    if wind_mps:
        raise ValueError("the tracking campaign flies in still air (indoors, as the paper's)")
    tasks = [Task(_fly, (i, seed, ideal, params), 1, f"walk {i}{' (ideal detector)' if ideal else ''}")
             for ideal in (False, True) for i in range(n)]
    both = (engine or Engine()).map(tasks)
    flights, ideal = both[:n], both[n:]
    ours, best = figures(flights), figures(ideal)
    names = [scene_of(i, seed).name for i in range(n)]
    by_scene = {name: [f for f, m in zip(flights, names, strict=True) if m == name] for name in dict.fromkeys(names)}
    scenes = {name: {"walks": len(fl), "success_pct": figures(fl)["success_pct"],
                     "identity_switches": sum(f.switches for f in fl)} for name, fl in by_scene.items()}
    photo_recall, where = _recall_photos(photos)
    out: JsonObject = {
        "campaign": "tracking", "n": n, "seed": seed, "walk_m": WALK_M, "walk_mps": WALK_MPS,
        "detector": "hog", **ours, "scenes": scenes,
        "ideal_detector": best,
        "detector_recall_rendered": _recall_rendered(flights),
        "detector_recall_photos": photo_recall, "photos": where,
        "paper": PAPER, "targets": TARGETS, "definitions": DEFINITIONS,
    }
    out["met"] = {k: ours[k] is not None and ours[k] <= v for k, v in TARGETS.items()}
    return out
