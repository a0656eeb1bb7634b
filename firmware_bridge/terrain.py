"""The floor under the vehicles: a flat floor at z = 0 plus boxes (furniture, roofs, the paper's
acrylic sheet) that may appear and go at given times. Heights for the ToF, surface temperatures
for the thermal camera: one map, so what the range finder sees is what the camera sees."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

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

    @property
    def outline(self) -> None:
        return None  # (its bounds are its shape)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return self.x_min, self.y_min, self.x_max, self.y_max


class Surface(Protocol):
    """What lies on the floor as the ToF and the camera see it: a top at a height, its
    temperature, where it is and when (a `Box`, or a world's polygon roof)."""

    @property
    def top_m(self) -> float: ...

    @property
    def temp_c(self) -> float | None: ...

    @property
    def appears_s(self) -> float: ...

    @property
    def removed_s(self) -> float: ...

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """x_min, y_min, x_max, y_max."""

    @property
    def outline(self) -> Sequence[tuple[float, float]] | None:
        """Its polygon's corners (the even-odd rule), or None when its bounds are its shape."""

    def there(self, t: float) -> bool: ...

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray: ...


@njit(cache=True)
def _on(j: int, px: float, py: float, bounds: np.ndarray, corner_at: np.ndarray, corners: np.ndarray) -> bool:
    """Whether point (px, py) is on surface j: inside its bounds and, for a polygon, inside it by
    the even-odd rule (protocols.world.covers's formula, point by point)."""
    if px < bounds[j, 0] or px > bounds[j, 2] or py < bounds[j, 1] or py > bounds[j, 3]:
        return False
    a, b = corner_at[j], corner_at[j + 1]
    if a == b:
        return True
    inside = False
    for k in range(a, b):
        x0, y0 = corners[k, 0], corners[k, 1]
        x1, y1 = (corners[k + 1, 0], corners[k + 1, 1]) if k + 1 < b else (corners[a, 0], corners[a, 1])
        if (y0 > py) != (y1 > py) and px < x0 + (py - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


@njit(cache=True)
def _heights(x: np.ndarray, y: np.ndarray, live: np.ndarray, top: np.ndarray, bounds: np.ndarray,
             corner_at: np.ndarray, corners: np.ndarray, out: np.ndarray) -> None:
    """The top under each point: the first live surface (highest first) it is on, else the floor."""
    for i in range(x.size):
        out[i] = 0.0
        for j in live:
            if _on(j, x[i], y[i], bounds, corner_at, corners):
                out[i] = max(top[j], 0.0)
                break


@njit(cache=True)
def _first_hits(origin: np.ndarray, rays: np.ndarray, live: np.ndarray, top: np.ndarray, temp: np.ndarray,
                bounds: np.ndarray, corner_at: np.ndarray, corners: np.ndarray, floor_c: float,
                out: np.ndarray) -> None:
    """The temperature each ray meets first: the highest live surface whose top it crosses on it."""
    ox, oy, oz = origin[0], origin[1], origin[2]
    for i in range(rays.shape[0]):
        out[i] = floor_c
        kx, ky = rays[i, 0] / -rays[i, 2], rays[i, 1] / -rays[i, 2]
        for j in live:
            d = oz - top[j]
            px = ox + d * kx
            if px < bounds[j, 0] or px > bounds[j, 2]:
                continue
            py = oy + d * ky
            if py < bounds[j, 1] or py > bounds[j, 3]:
                continue
            if corner_at[j] == corner_at[j + 1] or _on(j, px, py, bounds, corner_at, corners):
                out[i] = temp[j]
                break


class Terrain:
    """Height of whatever is under (x, y) at time t, and what a downward camera sees from above."""

    def __init__(self, boxes: Sequence[Surface] = (), floor_c: float = ROOM_C) -> None:
        self.boxes = tuple(boxes)
        self.floor_c = floor_c
        # The surfaces as arrays, highest first (equal tops in the given order), so that the
        # compiled scans stop at the first surface a point or a ray is on: a world of thousands of
        # leaks costs the tick what the few surfaces near the vehicle cost.
        order = sorted(range(len(self.boxes)), key=lambda j: -self.boxes[j].top_m)
        ranked = [self.boxes[j] for j in order]
        self._top = np.array([b.top_m for b in ranked], dtype=float)
        self._temp = np.array([floor_c if b.temp_c is None else b.temp_c for b in ranked], dtype=float)
        self._times = np.array([(b.appears_s, b.removed_s) for b in ranked], dtype=float).reshape(-1, 2)
        self._bounds = np.array([b.bounds for b in ranked], dtype=float).reshape(-1, 4)
        outlines = [list(b.outline or ()) for b in ranked]
        self._corner_at = np.cumsum([0] + [len(o) for o in outlines]).astype(np.int64)
        self._corners = np.array([c for o in outlines for c in o], dtype=float).reshape(-1, 2)

    def of(self, i: int) -> Terrain:
        """Vehicle i's terrain: this one, every vehicle's (`Terrains` gives each its own)."""
        return self

    def _live(self, t: float) -> np.ndarray:
        """The surfaces in place at time t, highest first."""
        return np.flatnonzero((self._times[:, 0] <= t) & (t < self._times[:, 1]))

    def height(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """The top of whatever is under each point (x, y) (any shape), the floor's 0 where nothing is."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        h = np.empty(x.shape)
        _heights(x.ravel(), y.ravel(), self._live(t), self._top, self._bounds, self._corner_at, self._corners,
                 h.reshape(-1))
        return h

    def seen_from_above(self, origin: np.ndarray, rays: np.ndarray, t: float) -> np.ndarray:
        """The surface temperature (C) each downward ray (K, 3) from `origin` meets first: the
        highest box top it crosses inside the box, else the floor (box sides are not modelled)."""
        live = self._live(t)
        live = live[self._top[live] <= origin[2]]
        if live.size:  # only what lies under the footprint: every ray's crossing of the lowest top, and the origin
            s = (origin[2] - self._top[live].min()) / -rays[:, 2]
            xs, ys = origin[0] + s * rays[:, 0], origin[1] + s * rays[:, 1]
            b = self._bounds[live]
            live = live[(b[:, 0] <= max(xs.max(), origin[0])) & (b[:, 2] >= min(xs.min(), origin[0]))
                        & (b[:, 1] <= max(ys.max(), origin[1])) & (b[:, 3] >= min(ys.min(), origin[1]))]
        temp = np.empty(len(rays))
        _first_hits(np.asarray(origin, dtype=float), np.ascontiguousarray(rays, dtype=float), live, self._top,
                    self._temp, self._bounds, self._corner_at, self._corners, self.floor_c, temp)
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
