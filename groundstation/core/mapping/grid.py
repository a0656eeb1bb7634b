"""The raster the survey's maps share: square cells over an axis-aligned area of the floor, row 0
at the lowest y (the room's frame; a picture of it is flipped to put +y up)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groundstation.core.mission.survey import MAP_CELLS_MAX  # (a mission whose map would pass it is refused)


class GridError(ValueError):
    """An area or cell that makes no map: the message says which."""


@dataclass(frozen=True)
class Grid:
    x0: float  # the first cell's lower-left corner (m)
    y0: float
    cell_m: float
    nx: int
    ny: int

    @classmethod
    def around(cls, lo: tuple[float, float], hi: tuple[float, float], cell_m: float, margin_m: float = 0.0) -> Grid:
        """The cells covering lo..hi (m) and `margin_m` round it."""
        if not (cell_m > 0.0 and math.isfinite(cell_m)):
            raise GridError(f"a map's cell must be a positive length, got {cell_m}")
        x0, y0 = float(lo[0]) - margin_m, float(lo[1]) - margin_m  # (plain floats: they go into messages)
        nx = max(1, math.ceil((hi[0] + margin_m - x0) / cell_m))
        ny = max(1, math.ceil((hi[1] + margin_m - y0) / cell_m))
        if nx * ny > MAP_CELLS_MAX:
            raise GridError(f"a {nx * cell_m:.0f} m x {ny * cell_m:.0f} m map at {cell_m} m cells is "
                            f"{nx * ny} cells, more than {MAP_CELLS_MAX}")
        return cls(x0, y0, cell_m, nx, ny)

    @property
    def shape(self) -> tuple[int, int]:
        return self.ny, self.nx

    @property
    def cell_area_m2(self) -> float:
        return self.cell_m * self.cell_m

    def cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The flat index of the cell each point (m) falls in, and which points fall in the grid."""
        ix = np.floor((np.asarray(x) - self.x0) / self.cell_m).astype(np.int64)
        iy = np.floor((np.asarray(y) - self.y0) / self.cell_m).astype(np.int64)
        inside = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        return np.where(inside, iy * self.nx + ix, 0), inside

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The cells' centres (m), each (ny, nx)."""
        xs = self.x0 + (np.arange(self.nx) + 0.5) * self.cell_m
        ys = self.y0 + (np.arange(self.ny) + 0.5) * self.cell_m
        return np.meshgrid(xs, ys)
