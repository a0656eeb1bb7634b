"""The MLX90640-D110 thermal camera looking down (the paper's rooftop survey): 32 x 24 pixels over
110 x 75 degrees, each pixel the surface temperature it sees with the sensor's noise.

It images the terrain's temperature map from the vehicle's true pose. Each pixel averages a 2 x 2
grid of rays, so an edge that cuts a pixel gives it a share of both sides, as the real optics do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_bridge.terrain import Terrain
from protocols.appchannel import THERMAL_FOV_DEG, THERMAL_SHAPE, thermal_rays


@dataclass(frozen=True)
class ThermalCameraParams:
    fov_across_deg: float = THERMAL_FOV_DEG[1]  # along the 32 columns (body y)
    fov_along_deg: float = THERMAL_FOV_DEG[0]  # along the 24 rows (body x)
    rate_hz: float = 4.0  # whole frames a second (the app runs the MLX90640 at 8 Hz a subpage); fits the radio
    noise_c: float = 0.5  # 1 sigma: the datasheet's +-1 C at two sigma
    subpixels: int = 2  # rays a pixel side


class ThermalCamera:
    """Frames of one camera fixed under the body, rows from front (+x) to back, columns from left
    (+y) to right: the image as seen from above with the nose up."""

    def __init__(self, rng: np.random.Generator, p: ThermalCameraParams | None = None) -> None:
        self.p = p or ThermalCameraParams()
        self.rng = rng
        fov = (self.p.fov_along_deg, self.p.fov_across_deg)
        self._body = thermal_rays(self.p.subpixels, fov).reshape(-1, 2)  # body-frame (x, y) per unit of depth

    def capture(self, pos: np.ndarray, yaw: float, terrain: Terrain, t: float) -> np.ndarray:
        """One frame (24, 32) in C from position `pos` (m) and heading `yaw` (rad)."""
        c, s = math.cos(yaw), math.sin(yaw)
        rays = np.empty((len(self._body), 3))
        rays[:, 0] = c * self._body[:, 0] - s * self._body[:, 1]
        rays[:, 1] = s * self._body[:, 0] + c * self._body[:, 1]
        rays[:, 2] = -1.0
        rows, cols = THERMAL_SHAPE
        k = self.p.subpixels
        seen = terrain.seen_from_above(np.asarray(pos, dtype=float), rays, t)
        noise = self.p.noise_c * self.rng.standard_normal(THERMAL_SHAPE)
        return seen.reshape(rows, k, cols, k).mean(axis=(1, 3)) + noise
