"""A tracking flight in lockstep: the vehicle up at its height, a person walking, the AI-deck's
frames rendered from the plant's true pose at the camera's rate, the station's own detector,
tracker and follow law on them, steering from the estimate as the live session does (the tracking
campaign, no sockets).

A command reaches the flight core a detector's time after its frame (plus the frame's crossing,
FRAME_CROSSING_S), as it would live. That time is drawn from a seeded model of the times the
detector was measured to take (`DetectorLatency`), not the time it takes on the machine flying the
campaign: the same seed flies the same flight on any machine, however busy (the live path keeps
its real clock). With `ideal`, the renderer's own box of the person stands in for the detector (no
detector time), to part the controller's share of the error from the detector's.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from firmware_bridge.front_camera import FrontCamera, FrontCameraParams, Seen
from firmware_bridge.people import Person
from firmware_bridge.plant import Plant
from firmware_bridge.terrain import Box
from groundstation.core.flight.command import Command, apply_command
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.core.tracking.detector import PERSON_IN_WINDOW, Detection, HogDetector, timed
from groundstation.core.tracking.follow import STEER_WITHIN_S, FollowSettings, Pursuit, errors
from groundstation.core.tracking.tracker import BoxTracker
from groundstation.programs.lockstep.harness import DT
from groundstation.programs.lockstep.scenario import CALIBRATE_S
from protocols.world import World

FRAME_CROSSING_S = 0.02  # a 13 kB JPEG over the deck's Wi-Fi to the station


@dataclass(frozen=True)
class DetectorLatency:
    """A log-normal model of the detector's time per frame, from its measured median and 95th
    percentile (`campaign tracking`'s `detector_ms_p50` and `_p95` on the project's machine,
    docs/BENCHMARKS.md)."""

    median_ms: float = 34.2
    p95_ms: float = 66.8

    def draw(self, rng: np.random.Generator) -> float:
        sigma = np.log(self.p95_ms / self.median_ms) / 1.6448536269514722  # (the normal's 95th percentile)
        return float(self.median_ms * np.exp(sigma * rng.standard_normal()))
HEIGHT_M = 1.0
CLIMB_S = 6.0  # from take-off to the walk's start


@dataclass
class FrameRecord:
    """One frame of the walk: the errors measured (None where the detector had no box of the
    target), the truth's, and the detector's time."""

    t_s: float
    lateral: float | None  # the detected target's centre from the frame's, a fraction of its width
    height: float | None
    true_lateral: float | None  # the renderer's box of the person, where it shows
    true_height: float | None
    in_view: bool
    detector_ms: float
    frame_to_command_ms: float | None
    seen: Seen | None
    detections: list[Detection] = field(default_factory=list)
    on_person: int | None = None  # whose true box the target's track took its detection on (the truth's id)


@dataclass
class TrackingFlight:
    frames: list[FrameRecord]
    lost_count: int  # the track lost, or gone over to another person (`switches` of them)
    final_distance_m: float
    switches: int = 0


def ideal_detections(seen: list[Seen]) -> list[Detection]:
    """The renderer's boxes as a detector's windows (the person PERSON_IN_WINDOW of its height)."""
    out = []
    for s in seen:
        x0, y0, x1, y1 = s.box
        cx, cy, h = (x0 + x1) / 2, (y0 + y1) / 2, (y1 - y0) / PERSON_IN_WINDOW
        out.append(Detection((cx - h / 4, cy - h / 2, cx + h / 4, cy + h / 2), 1.0))
    return out


def fly_tracking(people: list[Person], target_id: int, walk_s: float, world: World, *, seed: int = 0,
                 ideal: bool = False, fps: float = 15.0, settings: FollowSettings | None = None,
                 latency: DetectorLatency | None = None,
                 progress: Callable[[float], None] | None = None,
                 params: FlightParams | None = None, boxes: Sequence[Box] = (),
                 light: Callable[[float], float] | None = None) -> TrackingFlight:
    """Up to HEIGHT_M at the origin facing +x, then tracking the largest person for `walk_s`; the
    walk's clock starts at CALIBRATE_S + CLIMB_S (people's walks are given in that time). `boxes`
    stand in the camera's view (walls that hide people); `light(t)` is the room's light then. A
    track that goes over to another person counts as lost, as one that ends does."""
    plant, core = Plant(1, seed=seed), FlightCore(1, seed=seed, params=params)
    camera = FrontCamera(FrontCameraParams(rate_hz=fps), world, np.random.default_rng([seed, 1010]))
    detector = None if ideal else HogDetector()
    delay = _Delay(latency or DetectorLatency(), np.random.default_rng([seed, 2020]), ideal)
    tracker, pursuit = BoxTracker(), Pursuit(settings or FollowSettings())
    pwm = np.zeros((1, 4))
    start = CALIBRATE_S + CLIMB_S
    end = start + walk_s
    next_frame = start - 1.0  # (a second of frames before the walk: the tracker finds the person)
    pending: list[tuple[float, Command]] = []
    frames: list[FrameRecord] = []
    lost = 0
    had_target = False
    steps = int(end / DT)
    for k in range(steps):
        sample = plant.step(pwm, DT)
        t = plant.t
        if abs(t - CALIBRATE_S) < DT / 2:
            apply_command(core, 0, Command(Mode.HOLD, (0.0, 0.0, HEIGHT_M), yaw_rad=0.0, speed_mps=0.5))
        while pending and pending[0][0] <= t:
            apply_command(core, 0, pending.pop(0)[1])
        if t >= next_frame:
            next_frame += 1.0 / fps
            scene = (people, boxes, 1.0 if light is None else light(t))
            record, cmd = _frame(camera, detector, (tracker, pursuit), plant, core, scene, target_id, t, delay)
            if cmd is not None and record.frame_to_command_ms is not None:
                pending.append((t + record.frame_to_command_ms / 1000.0, cmd))
            if t >= start:
                frames.append(record)
                lost += had_target and tracker.target_id is None
            had_target = tracker.target_id is not None
        pwm = core.step(sample)
        if progress is not None and k % 200 == 0:
            progress(k / steps)
    x, y, *_ = plant.pos[0]
    px, py, *_ = next(p for p in people if p.person_id == target_id).walk.at(plant.t)
    switches = identity_switches([r.on_person for r in frames], target_id)
    return TrackingFlight(frames, lost + switches, float(np.hypot(px - x, py - y)), switches)


def identity_switches(on_person: Sequence[int | None], target_id: int) -> int:
    """How many times the track went over to someone else: each spell of frames whose detection
    lay on another person than the target, counted once (a frame with no detection continues
    whichever spell it falls in)."""
    count, away = 0, False
    for who in on_person:
        if who is None:
            continue
        count += who != target_id and not away
        away = who != target_id
    return count


@dataclass
class _Delay:
    """Each frame's time from its capture to its command: the latency model's draw (none for the
    ideal detector) plus the frame's crossing."""

    model: DetectorLatency
    rng: np.random.Generator
    ideal: bool

    def next_ms(self) -> float:
        return (0.0 if self.ideal else self.model.draw(self.rng)) + 1000.0 * FRAME_CROSSING_S


def _whose(detection: Detection, seen: list[Seen]) -> int | None:
    """The person whose true box holds the detection's centre (the nearest centre, where boxes overlap)."""
    x0, y0, x1, y1 = detection.box
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    holding = [s for s in seen if s.box[0] <= cx <= s.box[2] and s.box[1] <= cy <= s.box[3]]
    if not holding:
        return None
    return min(holding, key=lambda s: (cx - (s.box[0] + s.box[2]) / 2) ** 2 + (cy - (s.box[1] + s.box[3]) / 2) ** 2
               ).person_id


def _frame(camera: FrontCamera, detector: HogDetector | None, chase: tuple[BoxTracker, Pursuit], plant: Plant,
           core: FlightCore, scene: tuple[list[Person], Sequence[Box], float], target_id: int, t: float,
           delay: _Delay) -> tuple[FrameRecord, Command | None]:
    """One frame: rendered from the truth, seen by the detector, tracked, steered from the estimate
    as the session's autopilot steers (tracking mode's `_on_detections`)."""
    tracker, pursuit = chase
    people, boxes, light = scene
    img, seen = camera.render(plant.pos[0], float(plant.psi[0]), t, people, boxes, light)
    if detector is None:
        found, ms = ideal_detections(seen), 0.0
    else:
        found, ms = timed(detector, img, *tracker.search(t))
    tracker.update(t, found)
    if tracker.target_id is None:
        tracker.choose_largest()
    w, h = camera.p.width_px, camera.p.height_px
    target_seen = next((s for s in seen if s.person_id == target_id), None)
    true = errors(target_seen.box, w, h) if target_seen is not None else (None, None)
    in_view = target_seen is not None and target_seen.visible_fraction > 0.5
    track = tracker.target
    detected = None
    if track is not None:  # the detection the target's track took this frame: the paper's measure
        detected = next((d for d in found if track.last_seen_s == t and d.centred_in(track.box)), None)
    lateral, vertical = errors(detected.box, w, h) if detected is not None else (None, None)
    s = core.state
    pose = (float(s.x[0]), float(s.y[0]), float(s.z[0]), float(s.yaw[0]))
    fresh = track is not None and t - track.last_seen_s <= STEER_WITHIN_S
    go = pursuit.aim(t, pose, track.box if track is not None and fresh else None, (w, h),
                     track is not None and track.last_seen_s == t)
    speed = pursuit.settings.speed_mps
    cmd = None if go is None else Command(Mode.GOTO, go.target, yaw_rad=go.yaw_rad, speed_mps=speed)
    drawn = delay.next_ms()  # (drawn for every frame, steering or not: the draws keep in step with the frames)
    latency = None if cmd is None else drawn
    on = None if detected is None else _whose(detected, seen)
    return FrameRecord(t, lateral, vertical, true[0], true[1], in_view, ms, latency, target_seen, found, on), cmd
