"""The people who walk in the emulated world: where each is at a time, and where their limbs are.

A person follows a `Walk` (corners walked in order at a constant speed, then standing), with a
walking gait drawn from the usual body proportions (Winter, "Biomechanics and Motor Control of
Human Movement": segment lengths as fractions of the height) and the swing of a normal walk. Both
the emulated AI-deck's renderer and the tracking campaign read them, so a person is wherever the
time says, in a live flight or a lockstep one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

Vec2 = tuple[float, float]

# Joint heights and widths as fractions of the height (Winter's table of segment lengths).
HIP_Z, KNEE_Z, ANKLE_Z, SHOULDER_Z, HEAD_Z = 0.53, 0.285, 0.039, 0.818, 0.935
HEAD_R, HIP_HALF, SHOULDER_HALF, WAIST_HALF, TORSO_DEPTH = 0.062, 0.055, 0.118, 0.085, 0.12
WAIST_Z = 0.63
UPPER_ARM, FOREARM, FOOT = 0.188, 0.145, 0.12
ARM_OUT_RAD = 0.12  # the arms hang a little away from the body
STRIDE = 0.8  # a stride's length as a fraction of the height at a normal walk
HIP_SWING_RAD, ARM_SWING, KNEE_FLEX_RAD = 0.42, 0.6, 1.0


@dataclass(frozen=True)
class Walk:
    """Corners walked in order at `speed_mps` from `start_s`; then standing at the last, facing
    the last leg's way (or `heading_rad` for one who only stands)."""

    corners: tuple[Vec2, ...]
    speed_mps: float = 1.0
    start_s: float = 0.0
    heading_rad: float = 0.0

    def __post_init__(self) -> None:
        if not self.corners:
            raise ValueError("a walk needs at least one corner")
        if not (math.isfinite(self.speed_mps) and 0.0 <= self.speed_mps <= 3.0):
            raise ValueError(f"a person walks at 0..3 m/s, not {self.speed_mps}")

    @property
    def length_m(self) -> float:
        c = np.asarray(self.corners, dtype=float)
        return float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum()) if len(c) > 1 else 0.0

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """Where the walker is at t: x, y, heading (rad), speed now (m/s), distance walked (m)."""
        walked = 0.0 if self.speed_mps == 0 else max(0.0, t - self.start_s) * self.speed_mps
        heading = self.heading_rad
        left = walked
        for (x0, y0), (x1, y1) in zip(self.corners, self.corners[1:], strict=False):
            leg = math.hypot(x1 - x0, y1 - y0)
            if leg == 0:
                continue
            heading = math.atan2(y1 - y0, x1 - x0)
            if left < leg:
                s = left / leg
                return x0 + s * (x1 - x0), y0 + s * (y1 - y0), heading, self.speed_mps, walked
            left -= leg
        x, y = self.corners[-1]
        return x, y, heading, 0.0, min(walked, self.length_m)


def straight_walk(start: Vec2, heading_rad: float, length_m: float = 20.0, speed_mps: float = 1.0,
                  start_s: float = 0.0) -> Walk:
    """The paper's walk: straight ahead for 20 m at 1 m/s."""
    end = (start[0] + length_m * math.cos(heading_rad), start[1] + length_m * math.sin(heading_rad))
    return Walk((start, end), speed_mps, start_s, heading_rad)


def random_walk(rng: np.random.Generator, lo: Vec2, hi: Vec2, legs: int = 8, speed_mps: float = 1.0,
                start_s: float = 0.0) -> Walk:
    """Corners drawn uniformly inside the rectangle lo..hi, walked in turn."""
    pts = rng.uniform(lo, hi, size=(legs + 1, 2))
    return Walk(tuple((float(x), float(y)) for x, y in pts), speed_mps, start_s)


@dataclass(frozen=True)
class Person:
    """One walker and how they look to a greyscale camera (brightness 0..1)."""

    person_id: int
    walk: Walk
    height_m: float = 1.75
    shirt: float = 0.45
    trousers: float = 0.25
    skin: float = 0.62
    hair: float = 0.15
    stripes: int = 0  # horizontal stripes across the shirt, darker than it

    def __post_init__(self) -> None:
        if not 0.5 <= self.height_m <= 2.3:
            raise ValueError(f"a person's height of {self.height_m} m is not one the renderer draws")


def person_like(person_id: int, walk: Walk, rng: np.random.Generator) -> Person:
    """A person of a varied height and clothing, as in a crowd."""
    return Person(person_id, walk, height_m=float(rng.uniform(1.55, 1.95)), shirt=float(rng.uniform(0.12, 0.9)),
                  trousers=float(rng.uniform(0.08, 0.7)), skin=float(rng.uniform(0.35, 0.8)),
                  hair=float(rng.uniform(0.05, 0.6)), stripes=int(rng.choice([0, 0, 3, 5])))


@dataclass(frozen=True)
class Limb:
    """A body part drawn as a capsule between two points (or, for the torso, a box's corners)."""

    a: np.ndarray  # (3,) world
    b: np.ndarray
    width_m: float
    shade: float
    part: str


@dataclass
class Figure:
    """A person's body at one time: the limbs, and the torso as convex blocks (chest, pelvis), each
    given by its corners."""

    person: Person
    position: np.ndarray  # (3,) the feet's midpoint on the floor
    heading_rad: float
    limbs: list[Limb] = field(default_factory=list)
    torso: list[np.ndarray] = field(default_factory=list)


def figure(person: Person, t: float) -> Figure:
    """Where each limb of `person` is at t, in the walk's gait."""
    x, y, heading, speed, walked = person.walk.at(t)
    h = person.height_m
    amp = min(1.0, speed / 1.0)
    phase = 2.0 * math.pi * walked / (STRIDE * h)
    fwd = np.array([math.cos(heading), math.sin(heading), 0.0])
    side = np.array([-math.sin(heading), math.cos(heading), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    base = np.array([x, y, 0.0])

    def along(origin: np.ndarray, angle: float, length: float, out: np.ndarray | None = None) -> np.ndarray:
        """`length` from `origin`, `angle` forward of straight down (and ARM_OUT_RAD towards `out`)."""
        d = math.sin(angle) * fwd - math.cos(angle) * up
        if out is not None:
            d = math.cos(ARM_OUT_RAD) * d + math.sin(ARM_OUT_RAD) * out
        return origin + length * d

    fig = Figure(person, base, heading)
    for sign, leg_phase in ((1.0, phase), (-1.0, phase + math.pi)):
        hip = base + HIP_Z * h * up + sign * HIP_HALF * h * side
        thigh = amp * HIP_SWING_RAD * math.sin(leg_phase)
        knee_flex = amp * KNEE_FLEX_RAD * (0.1 + 0.9 * max(0.0, math.cos(leg_phase)) ** 2)
        knee = along(hip, thigh, (HIP_Z - KNEE_Z) * h)
        ankle = along(knee, thigh - knee_flex, (KNEE_Z - ANKLE_Z) * h)
        toe = ankle + FOOT * h * fwd - 0.025 * h * up
        fig.limbs += [Limb(hip, knee, 0.08 * h, person.trousers, "thigh"),
                      Limb(knee, ankle, 0.055 * h, person.trousers, "shin"),
                      Limb(ankle, toe, 0.035 * h, 0.12, "foot")]
        shoulder = base + (SHOULDER_Z - 0.02) * h * up + sign * (SHOULDER_HALF - 0.02) * h * side
        swing = -ARM_SWING * thigh
        elbow = along(shoulder, swing, UPPER_ARM * h, sign * side)
        wrist = along(elbow, swing + 0.2 + 0.3 * amp, FOREARM * h, sign * side)
        fig.limbs += [Limb(shoulder, elbow, 0.055 * h, person.shirt, "upper_arm"),
                      Limb(elbow, wrist, 0.042 * h, person.skin, "forearm")]
    neck_a = base + (SHOULDER_Z - 0.01) * h * up
    chin, crown = base + (HEAD_Z - HEAD_R) * h * up, base + (HEAD_Z + HEAD_R) * h * up
    fig.limbs.append(Limb(neck_a, chin, 0.05 * h, person.skin, "neck"))
    fig.limbs.append(Limb(chin + 0.045 * h * up, crown - 0.045 * h * up, 0.09 * h, person.skin, "head"))
    fig.limbs.append(Limb(crown - 0.05 * h * up, crown - 0.046 * h * up, 0.092 * h, person.hair, "hair"))

    def block(z0: float, half0: float, z1: float, half1: float) -> np.ndarray:
        return np.array([base + z * h * up + s * half * h * side + d * TORSO_DEPTH * h * fwd
                         for z, half in ((z0, half0), (z1, half1)) for s in (-1.0, 1.0) for d in (-0.5, 0.5)])

    fig.torso = [block(WAIST_Z, WAIST_HALF, SHOULDER_Z, SHOULDER_HALF),
                 block(HIP_Z - 0.03, HIP_HALF + 0.045, WAIST_Z + 0.01, WAIST_HALF)]
    return fig
