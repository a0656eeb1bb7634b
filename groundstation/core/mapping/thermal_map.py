"""The thermal map: every frame projected onto what was below it through the camera model (its
field of view, the estimated position and yaw, the ToF's separation, and the height map where it
knows the surface a pixel's ray meets), fused per cell, each pixel weighted by how squarely it saw
the cell: cos^4 of its angle off the vertical, since an oblique pixel spreads over more of the
floor and blurs an edge (over a flown block, cos^4 against cos^2 took the roofs' error from 1.01
to 0.98 C; cos^8 gave 0.95 but leaves a cell seen only obliquely nearly unweighted).

The vehicle hangs level under its balloon (the plant models no tilt), so yaw is the attitude a
frame needs. A 32 x 24 frame has too little texture to register against its neighbours (the
reason OpenDroneMap's feature matching does not apply): the pose places it."""

from __future__ import annotations

import math

import numpy as np

from groundstation.core.mapping.grid import Grid
from protocols.appchannel import THERMAL_FOV_DEG, THERMAL_SHAPE, thermal_rays

SUBPIXELS = 3  # rays a pixel side: a pixel's footprint spread over the cells it covers
DEPTH_STEP_M = 0.02  # a pixel's ray is followed down the height map in these steps to the first surface it meets
MIN_DEPTH_M = 0.05


class ThermalMap:
    def __init__(self, grid: Grid, subpixels: int = SUBPIXELS, fov_deg: tuple[float, float] = THERMAL_FOV_DEG) -> None:
        self.grid = grid
        rays = thermal_rays(subpixels, fov_deg)
        self._rays = rays.reshape(-1, 2)
        self._centres = thermal_rays(1, fov_deg).reshape(-1, 2)  # each pixel's own ray, for its depth
        rows, cols = np.indices(rays.shape[:2])
        self._pixel = ((rows // subpixels) * THERMAL_SHAPE[1] + cols // subpixels).ravel()
        self._weight = 1.0 / (1.0 + np.sum(self._rays**2, axis=1)) ** 2  # cos^4 off the vertical
        n = grid.nx * grid.ny
        self._w, self._wt, self._count = np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int32)
        self._squarely = np.zeros(n)  # per cell, the sum over the frames that saw it of their mean weight there
        self.frames = 0

    def add(self, celsius: np.ndarray, x: float, y: float, z: float, yaw: float, sep: float,
            surface: np.ndarray | None = None) -> int:
        """One frame (24, 32) in C taken at (x, y, z) (m, z above the take-off floor) with heading
        `yaw` (rad) and `sep` (m) above what was below; `surface`, the height map on this grid (NaN
        where unknown). Returns the cells it fell on."""
        c, s = math.cos(yaw), math.sin(yaw)
        ex = c * self._rays[:, 0] - s * self._rays[:, 1]
        ey = s * self._rays[:, 0] + c * self._rays[:, 1]
        depth = np.full(len(ex), max(sep, MIN_DEPTH_M))
        if surface is not None and z > MIN_DEPTH_M + DEPTH_STEP_M:
            depth = self._depths(surface, x, y, z, c, s, sep)[self._pixel]
        idx, inside = self.grid.cells(x + depth * ex, y + depth * ey)
        t = np.asarray(celsius, dtype=float).ravel()[self._pixel]
        n = self.grid.nx * self.grid.ny
        w = np.bincount(idx[inside], weights=self._weight[inside], minlength=n)
        self._w += w
        self._wt += np.bincount(idx[inside], weights=(self._weight * t)[inside], minlength=n)
        rays = np.bincount(idx[inside], minlength=n)
        seen = np.flatnonzero(rays)
        self._count[seen] += 1
        self._squarely[seen] += w[seen] / rays[seen]
        self.frames += 1
        return len(seen)

    def _depths(self, surface: np.ndarray, x: float, y: float, z: float, c: float, s: float,
                sep: float) -> np.ndarray:
        """How far below the camera each pixel's ray meets a surface: the first step down it at or
        under the height map there (a roof's edge hides the ground beyond it, as the optics see);
        unknown surface counts as the one below the vehicle."""
        ex = c * self._centres[:, 0] - s * self._centres[:, 1]
        ey = s * self._centres[:, 0] + c * self._centres[:, 1]
        below = z - sep
        d = np.arange(MIN_DEPTH_M, z + DEPTH_STEP_M, DEPTH_STEP_M)[:, None]  # (steps, 1)
        idx, inside = self.grid.cells(x + d * ex, y + d * ey)
        h = np.where(inside, surface.ravel()[idx], np.nan)
        met = z - d <= np.where(np.isfinite(h), h, below)
        first = np.argmax(met, axis=0)
        return np.where(met.any(axis=0), d[first, 0], max(sep, MIN_DEPTH_M))

    def mean_c(self) -> np.ndarray:
        """The fused temperature of each cell (C); NaN where no frame saw it."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._w > 0, self._wt / self._w, np.nan).reshape(self.grid.shape)

    def count(self) -> np.ndarray:
        """How many frames saw each cell."""
        return self._count.reshape(self.grid.shape)

    def confidence(self) -> np.ndarray:
        """0..1 per cell: 1 - exp(-w), w the frames that saw it, each weighted by how squarely (one
        frame straight down: 0.63, three: 0.95)."""
        return (1.0 - np.exp(-self._squarely)).reshape(self.grid.shape)
