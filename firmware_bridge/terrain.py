"""The floor under the vehicles: a flat floor at z = 0 plus boxes (furniture, roofs, the paper's
acrylic sheet) that may appear and go at given times. Heights for the ToF, surface temperatures
for the thermal camera: one map, so what the range finder sees is what the camera sees."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

ROOM_C = 21.0  # the floor, and any box whose temperature is not given


@dataclass(frozen=True)
class Box:
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    top_m: float  # height of the box's top above the floor (0: a flat patch, a warm spot on the floor)
    appears_s: float = 0.0  # time the box is put in place
    removed_s: float = float("inf")
    temp_c: float | None = None  # its top's surface temperature; None: the room's

    def there(self, t: float) -> bool:
        return self.appears_s <= t < self.removed_s

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (x >= self.x_min) & (x <= self.x_max) & (y >= self.y_min) & (y <= self.y_max)


class Surface(Protocol):
    """What lies on the floor as the ToF and the camera see it: a top at a height, its
    temperature, where it is and when (a `Box`, or a world's polygon roof)."""

    @property
    def top_m(self) -> float: ...

    @property
    def temp_c(self) -> float | None: ...

    def there(self, t: float) -> bool: ...

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray: ...


class Terrain:
    """Height of whatever is under (x, y) at time t, and what a downward camera sees from above."""

    def __init__(self, boxes: Sequence[Surface] = (), floor_c: float = ROOM_C) -> None:
        self.boxes = tuple(boxes)
        self.floor_c = floor_c

    def of(self, i: int) -> Terrain:
        """Vehicle i's terrain: this one, every vehicle's (`Terrains` gives each its own)."""
        return self

    def height(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        h = np.zeros_like(x)
        for b in self.boxes:
            if b.there(t):
                h = np.where(b.covers(x, y), np.maximum(h, b.top_m), h)
        return h

    def seen_from_above(self, origin: np.ndarray, rays: np.ndarray, t: float) -> np.ndarray:
        """The surface temperature (C) each downward ray (K, 3) from `origin` meets first: the
        highest box top it crosses inside the box, else the floor (box sides are not modelled)."""
        temp = np.full(len(rays), self.floor_c)
        best = np.full(len(rays), -np.inf)  # the height of the surface each ray has met so far
        for b in self.boxes:
            if not b.there(t) or b.top_m > origin[2]:
                continue
            s = (origin[2] - b.top_m) / -rays[:, 2]
            hit = b.covers(origin[0] + s * rays[:, 0], origin[1] + s * rays[:, 1]) & (b.top_m > best)
            best = np.where(hit, b.top_m, best)
            temp = np.where(hit, self.floor_c if b.temp_c is None else b.temp_c, temp)
        return temp


class Terrains:
    """A terrain for each vehicle of one batch: surveys of different blocks (or walks through
    different rooms) flown side by side in lockstep, each vehicle's ToF over its own floor. The
    plant asks it what it asks a `Terrain`; the cameras take their vehicle's `of(i)`."""

    def __init__(self, per_vehicle: Sequence[Terrain]) -> None:
        self.per_vehicle = tuple(per_vehicle)
        self.boxes = tuple(b for t in {id(t): t for t in self.per_vehicle}.values() for b in t.boxes)
        same: dict[int, list[int]] = {}
        for i, t in enumerate(self.per_vehicle):
            same.setdefault(id(t), []).append(i)
        self._groups = [(self.per_vehicle[idx[0]], np.array(idx)) for idx in same.values()]

    def of(self, i: int) -> Terrain:
        return self.per_vehicle[i]

    def height(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """Each vehicle's height of what is under it, on its own terrain (x, y: one per vehicle)."""
        h = np.zeros_like(x)
        for terrain, idx in self._groups:
            h[idx] = terrain.height(x[idx], y[idx], t)
        return h
