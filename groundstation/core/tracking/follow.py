"""Tracking mode's control law: from where the target is in the frame to where the vehicle should
be and face, as the paper's tracker does it (Sec. 6.1): the heading turned by the horizontal
error, the height moved by the vertical one, and, beyond the paper, the distance held from the
box's size, so that a person walking away is followed rather than watched shrink, and the heading
led by how fast the person goes round the vehicle.

It reads only the frame's box and the station's own estimate of the vehicle (never the
simulator's truth). The camera model is the deck's: a pinhole of protocols.cpx.HM01B0_FOV_DEG
across the frame's width, looking level along the heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from groundstation.core.tracking.detector import PERSON_IN_WINDOW, Box
from protocols.cpx import HM01B0_FOV_DEG

STEER_WITHIN_S = 0.4  # a target's box unseen longer than this is not steered by (its prediction drifts)
COAST_S = 2.5  # ... and the vehicle flies on towards where the person is going for this long at most
ALPHA, BETA = 0.5, 0.15  # the pursuit's gains on a fresh sighting's position and on its velocity


@dataclass(frozen=True)
class FollowSettings:
    distance_m: float = 2.5  # held from the person (a person 100-200 px tall: the detector's range)
    person_height_m: float = 1.7  # assumed, for the distance a box's height means
    max_step_m: float = 3.0  # the setpoint at most this far ahead of the vehicle (so it flies at speed_mps)
    min_z_m: float = 0.4
    max_z_m: float = 2.5
    speed_mps: float = 1.5  # the setpoint's speed: a walker's 1 m/s with room to catch up
    lead_s: float = 0.5  # the heading turned ahead of the person by how far they go round it in this long


@dataclass(frozen=True)
class FollowCommand:
    target: tuple[float, float, float]  # where to be (m)
    yaw_rad: float  # which way to face: at the target
    distance_m: float  # how far the target is thought to be

    def person_xy(self, x: float, y: float) -> tuple[float, float]:
        """Where on the floor the person is thought to be, seen from the vehicle at (x, y)."""
        return x + self.distance_m * math.cos(self.yaw_rad), y + self.distance_m * math.sin(self.yaw_rad)


def focal_px(width_px: int) -> float:
    return width_px / 2.0 / math.tan(math.radians(HM01B0_FOV_DEG) / 2.0)


def errors(box: Box, width_px: int, height_px: int) -> tuple[float, float]:
    """The paper's tracking errors: the box's centre from the frame's centre, as fractions of the
    frame's width (right +) and height (up +)."""
    x0, y0, x1, y1 = box
    return ((x0 + x1) / 2.0 - width_px / 2.0) / width_px, (height_px / 2.0 - (y0 + y1) / 2.0) / height_px


def follow(box: Box, width_px: int, height_px: int, pose: tuple[float, float, float, float],
           settings: FollowSettings = FollowSettings()) -> FollowCommand:
    """The setpoint that brings the target's box to the frame's centre at the distance held;
    `pose` is the vehicle's estimate: x, y, z (m), yaw (rad)."""
    x, y, z, yaw = pose
    f = focal_px(width_px)
    lateral, vertical = errors(box, width_px, height_px)
    bearing = yaw - math.atan2(lateral * width_px, f)
    elevation = math.atan2(vertical * height_px, f)
    person_px = PERSON_IN_WINDOW * max(box[3] - box[1], 1.0)
    distance = f * settings.person_height_m / person_px
    step = max(-settings.max_step_m, min(settings.max_step_m, distance - settings.distance_m))
    tz = max(settings.min_z_m, min(settings.max_z_m, z + distance * math.tan(elevation)))
    target = (x + step * math.cos(bearing), y + step * math.sin(bearing), tz)
    return FollowCommand(target, bearing, distance)


@dataclass(frozen=True)
class TrackStart:
    """What the pilot asks tracking mode for: whom (the largest person in view, or the one at a
    pixel of the frame), how long a lost target is waited for before holding, and how to follow."""

    choose: Literal["largest", "at"] = "largest"
    u_px: float = 0.0
    v_px: float = 0.0
    lost_after_s: float = 3.0
    settings: FollowSettings = field(default_factory=FollowSettings)


@dataclass
class TrackingRun:
    """Tracking mode as it goes: what was asked, when the target was last seen (monotonic s), and
    the pursuit of it."""

    request: TrackStart
    last_seen_s: float
    target_id: int | None = None
    pursuit: Pursuit = field(init=False)

    def __post_init__(self) -> None:
        self.pursuit = Pursuit(self.request.settings)


@dataclass
class Pursuit:
    """Where the tracked person is on the floor and how they move, from each fresh sighting (an
    alpha-beta filter over the positions the follow law reads off the box), so that frames without
    them are flown through towards where they are going rather than held: a person who walks on
    while the detector misses them is still in view when it finds them again."""

    settings: FollowSettings
    xy: tuple[float, float] | None = None
    v: tuple[float, float] = (0.0, 0.0)
    t_s: float = 0.0
    z_m: float = 1.0

    def seen(self, t_s: float, go: FollowCommand, pose: tuple[float, float, float, float]) -> None:
        mx, my = go.person_xy(pose[0], pose[1])
        self.z_m = go.target[2]
        if self.xy is None:
            self.xy, self.t_s = (mx, my), t_s
            return
        dt = max(1e-3, t_s - self.t_s)
        px, py = self.xy[0] + self.v[0] * dt, self.xy[1] + self.v[1] * dt
        rx, ry = mx - px, my - py
        self.xy = (px + ALPHA * rx, py + ALPHA * ry)
        self.v = (self.v[0] + BETA * rx / dt, self.v[1] + BETA * ry / dt)
        self.t_s = t_s

    def aim(self, t_s: float, pose: tuple[float, float, float, float], box: Box | None, size: tuple[int, int],
            detected_now: bool) -> FollowCommand | None:
        """A frame's setpoint: from the target's box while it is fresh (`box`, None when it is not),
        a detection in this very frame also feeding the pursuit; else towards where the person is
        going (None once they have been unseen for COAST_S)."""
        if box is None:
            return self.coast(t_s, pose)
        go = follow(box, size[0], size[1], pose, self.settings)
        if detected_now:
            self.seen(t_s, go, pose)
        return go if self.xy is None else self.lead(go, pose)

    def lead(self, go: FollowCommand, pose: tuple[float, float, float, float]) -> FollowCommand:
        """`go` facing where the person will be `lead_s` on, by the rate they go round the vehicle:
        a heading that only answers the box's offset lags a walker by the turn's own delay
        (measured: half the lateral error, docs/BENCHMARKS.md)."""
        mx, my = go.person_xy(pose[0], pose[1])
        rx, ry = mx - pose[0], my - pose[1]
        rate = (rx * self.v[1] - ry * self.v[0]) / max(rx * rx + ry * ry, 0.25)  # rad/s (0.5 m at least)
        return FollowCommand(go.target, go.yaw_rad + rate * self.settings.lead_s, go.distance_m)

    def coast(self, t_s: float, pose: tuple[float, float, float, float]) -> FollowCommand | None:
        """The setpoint towards where the person should be now, if they were seen within COAST_S."""
        if self.xy is None or t_s - self.t_s > COAST_S:
            return None
        dt = t_s - self.t_s
        px, py = self.xy[0] + self.v[0] * dt, self.xy[1] + self.v[1] * dt
        x, y, _, _ = pose
        distance = math.hypot(px - x, py - y)
        bearing = math.atan2(py - y, px - x)
        step = max(-self.settings.max_step_m, min(self.settings.max_step_m, distance - self.settings.distance_m))
        target = (x + step * math.cos(bearing), y + step * math.sin(bearing), self.z_m)
        return FollowCommand(target, bearing, distance)
