"""The world a vehicle flies over, as a file: the ground's temperature, the room's walls, and roofs
(boxes or polygons with a height and a surface temperature, and warm leak patches on them). `load`
reads a world file or names a built-in one (`block`, the lab-scale block of roofs; `random:SEED`,
one for campaigns). A bad file is refused with a `WorldError` naming the field.

Both sides read it: the emulated vehicle senses it (`firmware_bridge.world.terrain`) and the
station draws its roofs, as a map of the block would give them. Leaks are in the world for the
camera to find: the station never shows them."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from protocols.status import RoofOutline
from protocols.telemetry import TOF_MAX_M

Vec2 = tuple[float, float]


def covers(corners: Sequence[Vec2], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Which of the points (x, y) lie inside the polygon (the even-odd rule)."""
    p = np.asarray(corners, dtype=float)
    inside = np.zeros(np.shape(x), bool)
    for (x0, y0), (x1, y1) in zip(p, np.roll(p, -1, axis=0), strict=True):
        with np.errstate(divide="ignore", invalid="ignore"):
            inside ^= ((y0 > y) != (y1 > y)) & (x < x0 + (y - y0) * (x1 - x0) / (y1 - y0))
    return inside


# What one world may hold, all told: the emulated camera scans the surfaces under its footprint
# every subpage, inside the vehicle's 10 ms tick. At these limits, everything in view from the
# ToF's full range, a frame costs a few milliseconds (`beavis-gs bench world`); a world of 200
# roofs x 50 leaks cost 28 ms, and 850 ms before the scan was compiled.
LEAKS_MAX = 1000
CORNERS_MAX = 2000  # every roof's corners (a box has four)


class WorldError(ValueError):
    """A world file that cannot be flown: the message names the file and the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Leak(_Strict):
    """A warm square patch on a roof: heat escaping."""

    x: float
    y: float
    size_m: float = Field(gt=0.0, le=5.0, description="the patch's side")
    temp_c: float = Field(ge=-40.0, le=150.0)


class Roof(_Strict):
    """A flat roof: an axis-aligned box ([x_min, y_min, x_max, y_max]) or a polygon, either one."""

    name: str = Field(default="", max_length=40)
    box: tuple[float, float, float, float] | None = None
    polygon: list[Vec2] | None = Field(default=None, min_length=3, max_length=100)
    height_m: float = Field(gt=0.0, lt=TOF_MAX_M)
    temp_c: float = Field(ge=-40.0, le=150.0, description="its surface temperature")
    leaks: list[Leak] = Field(default_factory=list, max_length=50)

    @model_validator(mode="after")
    def _one_shape(self) -> Roof:
        if (self.box is None) == (self.polygon is None):
            raise ValueError("a roof is a box or a polygon: give exactly one")
        if self.box is not None and not (self.box[0] < self.box[2] and self.box[1] < self.box[3]):
            raise ValueError(f"box {list(self.box)} must be [x_min, y_min, x_max, y_max] with min below max")
        for i, leak in enumerate(self.leaks):
            if not self.covers(np.array([leak.x]), np.array([leak.y]))[0]:
                raise ValueError(f"leak {i + 1} at ({leak.x}, {leak.y}) is not on the roof")
        return self

    def corners(self) -> list[Vec2]:
        if self.polygon is not None:
            return list(self.polygon)
        assert self.box is not None
        x0, y0, x1, y1 = self.box
        return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Which of the points (x, y) are on the roof."""
        return covers(self.corners(), x, y)


class Walls(_Strict):
    """The room: the floor's extent the walls stand round, and their height."""

    min: Vec2 = (-6.0, -5.0)
    max: Vec2 = (6.0, 5.0)
    height_m: float = Field(default=3.0, gt=0.0, le=20.0)

    @model_validator(mode="after")
    def _ordered(self) -> Walls:
        if not (self.min[0] < self.max[0] and self.min[1] < self.max[1]):
            raise ValueError(f"min {list(self.min)} must be below max {list(self.max)} on both axes")
        return self


class World(_Strict):
    ground_c: float = Field(default=8.0, ge=-40.0, le=80.0, description="the ground's surface temperature")
    walls: Walls = Field(default_factory=Walls)
    roofs: list[Roof] = Field(default_factory=list, max_length=200)

    @model_validator(mode="after")
    def _inside(self) -> World:
        (x0, y0), (x1, y1) = self.walls.min, self.walls.max
        for i, roof in enumerate(self.roofs):
            xs, ys = zip(*roof.corners(), strict=True)
            if min(xs) < x0 or max(xs) > x1 or min(ys) < y0 or max(ys) > y1:
                raise ValueError(f"roof {i + 1} ({roof.name or 'unnamed'}) stands outside the walls")
        leaks = sum(len(roof.leaks) for roof in self.roofs)
        if leaks > LEAKS_MAX:
            raise ValueError(f"{leaks} leaks in all: a world holds at most {LEAKS_MAX}, so that the emulated "
                             "camera keeps the vehicle's 10 ms tick")
        corners = sum(len(roof.corners()) for roof in self.roofs)
        if corners > CORNERS_MAX:
            raise ValueError(f"{corners} roof corners in all (a box has four): a world holds at most "
                             f"{CORNERS_MAX}, so that the emulated camera keeps the vehicle's 10 ms tick")
        return self


def block() -> World:
    """The built-in block at the lab's scale (indoors, the ToF's 4 m): eight roofs from 0.2 to
    1.2 m in a 10 m x 8 m area, three of them leaking, one an L-shaped polygon."""
    return World.model_validate({
        "ground_c": 8.0, "walls": {"min": [-6.0, -5.0], "max": [6.0, 5.0], "height_m": 3.0},
        "roofs": [
            {"name": "A", "box": [-4.5, -3.5, -2.5, -1.5], "height_m": 0.6, "temp_c": 11.0,
             "leaks": [{"x": -3.2, "y": -2.4, "size_m": 0.3, "temp_c": 24.0}]},
            {"name": "B", "box": [-1.8, -3.6, 0.2, -2.0], "height_m": 1.0, "temp_c": 10.5},
            {"name": "C", "box": [1.0, -3.5, 2.6, -1.6], "height_m": 0.3, "temp_c": 12.0,
             "leaks": [{"x": 1.6, "y": -2.2, "size_m": 0.25, "temp_c": 22.0}]},
            {"name": "D", "box": [3.2, -3.0, 4.6, -0.8], "height_m": 0.8, "temp_c": 11.5},
            {"name": "E", "polygon": [[-4.6, 0.5], [-2.2, 0.5], [-2.2, 1.6], [-3.4, 1.6], [-3.4, 3.4], [-4.6, 3.4]],
             "height_m": 1.2, "temp_c": 10.0, "leaks": [{"x": -4.0, "y": 2.8, "size_m": 0.3, "temp_c": 26.0}]},
            {"name": "F", "box": [-1.6, 0.8, 0.4, 2.4], "height_m": 0.2, "temp_c": 13.0},
            {"name": "G", "box": [1.0, 1.0, 2.4, 3.6], "height_m": 0.5, "temp_c": 11.0},
            {"name": "H", "box": [3.0, 1.2, 4.5, 3.2], "height_m": 0.9, "temp_c": 12.5},
        ]})


def random_world(seed: int) -> World:
    """A block of 6 to 10 box roofs (0.2-1.2 m, none overlapping) in a 10 m x 8 m area, about a
    third of them with one to three leaks, and the take-off pad at the origin clear: the
    campaigns' worlds."""
    rng = np.random.default_rng(seed)
    roofs: list[dict[str, object]] = []
    boxes: list[tuple[float, float, float, float]] = []
    wanted = int(rng.integers(6, 11))
    for _ in range(500):  # (placements tried; a block fills in a few dozen)
        if len(roofs) == wanted:
            break
        w, d = rng.uniform(1.0, 2.2, size=2)
        x0, y0 = float(rng.uniform(-5.0, 5.0 - w)), float(rng.uniform(-4.0, 4.0 - d))
        box = (round(x0, 2), round(y0, 2), round(x0 + w, 2), round(y0 + d, 2))
        if not all(_apart(box, other) for other in (*boxes, PAD)):
            continue
        boxes.append(box)
        leaks = [{"x": round(float(rng.uniform(box[0] + 0.2, box[2] - 0.2)), 2),
                  "y": round(float(rng.uniform(box[1] + 0.2, box[3] - 0.2)), 2),
                  "size_m": round(float(rng.uniform(0.2, 0.4)), 2), "temp_c": round(float(rng.uniform(20, 30)), 1)}
                 for _ in range(int(rng.integers(1, 4)) if rng.random() < 0.35 else 0)]
        roofs.append({"name": chr(ord("A") + len(roofs)), "box": box, "leaks": leaks,
                      "height_m": round(float(rng.uniform(0.2, 1.2)), 2),
                      "temp_c": round(float(rng.uniform(9.0, 13.0)), 1)})
    return World.model_validate({"ground_c": 8.0, "roofs": roofs})


def crowded() -> World:
    """A world at every limit at once, all of it under the camera from the ToF's full range over
    the origin: 200 ten-cornered roofs in a 10 m x 5 m block, ten leaks on each (the benchmark's
    and the limit test's worst case)."""
    corners = CORNERS_MAX // 200
    ring = [(0.22 * math.cos(2 * math.pi * k / corners), 0.22 * math.sin(2 * math.pi * k / corners))
            for k in range(corners)]
    per_roof = LEAKS_MAX // 200
    roofs = []
    for i in range(200):
        cx, cy = -4.75 + 0.5 * (i % 20), -2.25 + 0.5 * (i // 20)
        roofs.append({"name": f"R{i + 1}", "polygon": [[cx + dx, cy + dy] for dx, dy in ring],
                      "height_m": 0.2 + 0.1 * (i % 11), "temp_c": 11.0,
                      "leaks": [{"x": cx + 0.12 * math.cos(k), "y": cy + 0.12 * math.sin(k), "size_m": 0.04,
                                 "temp_c": 25.0} for k in range(per_roof)]})
    return World.model_validate({"ground_c": 8.0, "roofs": roofs})


PAD = (-0.5, -0.5, 0.5, 0.5)  # the take-off pad a random block leaves clear


def _apart(a: tuple[float, ...], b: tuple[float, ...], gap_m: float = 0.4) -> bool:
    """Two boxes at least `gap_m` apart (a street between them)."""
    return a[2] + gap_m <= b[0] or b[2] + gap_m <= a[0] or a[3] + gap_m <= b[1] or b[3] + gap_m <= a[1]


def outlines(world: World) -> tuple[RoofOutline, ...]:
    """The roofs as the station shows them: outline and height, no leaks."""
    return tuple(RoofOutline(r.name, tuple(r.corners()), r.height_m) for r in world.roofs)


WORLD_HELP = ('what the emulated vehicle flies over: "block" (the built-in block of roofs), "random:SEED" '
              "(a random block), or a world file (JSON); default: an empty room")


def load(spec: str) -> World:
    """`block`, `random:SEED` or a world file's path."""
    if spec == "block":
        return block()
    if spec.startswith("random:"):
        try:
            return random_world(int(spec.removeprefix("random:")))
        except ValueError:
            raise WorldError(f"random:SEED takes a whole number, got {spec!r}") from None
    path = Path(spec)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise WorldError(f"{path}: cannot read it: {exc.strerror}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WorldError(f"{path}: not a JSON world file: {exc}") from None
    except RecursionError:  # (json's decoder recurses once per level)
        raise WorldError(f"{path}: nested too deeply to be a world file") from None
    try:
        return World.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(part) for part in first["loc"]) or "the file"
        raise WorldError(f"{path}: {where}: {first['msg']}") from None
