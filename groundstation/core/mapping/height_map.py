"""The height map: the height of what was below the vehicle (a surface model), from its estimated
position and the ToF's separation, per cell of the survey's grid. The ToF sees one spot, so a
survey's transects leave stripes; `filled` extends each sample to the cells nearest it."""

from __future__ import annotations

import cv2
import numpy as np

from groundstation.core.mapping.grid import Grid


class HeightMap:
    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self._sum = np.zeros(grid.ny * grid.nx)
        self._n = np.zeros(grid.ny * grid.nx)

    def add(self, x: np.ndarray, y: np.ndarray, z: np.ndarray, sep: np.ndarray) -> None:
        """Samples of the estimated position (m) and the separation below it (m)."""
        idx, inside = self.grid.cells(x, y)
        np.add.at(self._sum, idx[inside], (np.asarray(z) - np.asarray(sep))[inside])
        np.add.at(self._n, idx[inside], 1.0)

    @property
    def samples(self) -> np.ndarray:
        return self._n.reshape(self.grid.shape)

    def surface(self) -> np.ndarray:
        """The mean height sampled in each cell (m above the take-off floor); NaN where none was."""
        with np.errstate(invalid="ignore"):
            return (self._sum / np.where(self._n > 0, self._n, np.nan)).reshape(self.grid.shape)

    def filled(self, within_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Each cell given its nearest sample's height where one lies within `within_m`, else NaN;
        and each cell's distance to that sample (m). (OpenCV's labelled distance transform finds the
        nearest sample of every cell at once.)"""
        h = self.surface()
        known = np.isfinite(h)
        if not known.any():
            return np.full(self.grid.shape, np.nan), np.full(self.grid.shape, np.inf)
        dist, labels = cv2.distanceTransformWithLabels((~known).astype(np.uint8), cv2.DIST_L2, 5,
                                                       labelType=cv2.DIST_LABEL_PIXEL)
        value = np.zeros(int(labels.max()) + 1)
        value[labels[known]] = h[known]
        dist_m = dist * self.grid.cell_m
        return np.where(dist_m <= within_m, value[labels], np.nan), dist_m
