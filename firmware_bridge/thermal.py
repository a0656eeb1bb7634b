"""The MLX90640-D110 thermal camera looking down (the paper's rooftop survey): 32 x 24 pixels over
110 x 75 degrees, each pixel the surface temperature it sees with the sensor's noise.

It images the terrain's temperature map from the vehicle's true pose. Each pixel averages a 2 x 2
grid of rays, so an edge that cuts a pixel gives it a share of both sides, as the real optics do.

It is not the camera the station's mapper assumes, as no real one is: its field of view and its
mounting are off by a calibration's error (a few per cent, a degree or two), and each pixel keeps
an offset and a gain of its own that the part's calibration leaves (its fixed pattern), on top of
the white noise of each reading. The station must map with what it believes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_bridge.terrain import Terrain
from protocols.appchannel import THERMAL_FOV_DEG, THERMAL_SHAPE, thermal_rays

PATTERN_REF_C = 25.0  # where a pixel's gain error vanishes: near the die's own temperature


@dataclass(frozen=True)
class ThermalCameraParams:
    fov_across_deg: float = THERMAL_FOV_DEG[1]  # along the 32 columns (body y)
    fov_along_deg: float = THERMAL_FOV_DEG[0]  # along the 24 rows (body x)
    rate_hz: float = 4.0  # whole frames a second (the app runs the MLX90640 at 8 Hz a subpage); fits the radio
    noise_c: float = 0.5  # 1 sigma: the datasheet's +-1 C at two sigma
    subpixels: int = 2  # rays a pixel side
    # How this part differs from the nominal camera the station maps with (assumptions: a lens's
    # field of view within a few per cent of its datasheet's, a board mounted within two degrees).
    fov_error: tuple[float, float] = (0.02, -0.015)  # along, across: the tangent of the half-angle, relative
    tilt_deg: tuple[float, float] = (1.5, -1.0)  # about body x (roll), about body y (pitch)
    pattern_offset_c: float = 0.3  # 1 sigma, per pixel, fixed for the part
    pattern_gain: float = 0.01  # 1 sigma, per pixel, relative to the scene's departure from the die's


class ThermalCamera:
    """Frames of one camera fixed under the body, rows from front (+x) to back, columns from left
    (+y) to right: the image as seen from above with the nose up."""

    def __init__(self, rng: np.random.Generator, p: ThermalCameraParams | None = None) -> None:
        self.p = p or ThermalCameraParams()
        self.rng = rng
        fov = (self.p.fov_along_deg, self.p.fov_across_deg)
        body = thermal_rays(self.p.subpixels, fov).reshape(-1, 2) * (1.0 + np.array(self.p.fov_error))
        # Tilted: each ray (x, y, -1) turned by roll about x, then pitch about y, and renormalised to a unit of depth.
        roll, pitch = (math.radians(a) for a in self.p.tilt_deg)
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        x, y, z = body[:, 0], body[:, 1], -np.ones(len(body))
        y, z = cr * y - sr * z, sr * y + cr * z
        x, z = cp * x + sp * z, -sp * x + cp * z
        self._body = np.column_stack([x / -z, y / -z])  # body-frame (x, y) per unit of depth
        self.offset_c = self.p.pattern_offset_c * rng.standard_normal(THERMAL_SHAPE)
        self.gain = 1.0 + self.p.pattern_gain * rng.standard_normal(THERMAL_SHAPE)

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
        seen = seen.reshape(rows, k, cols, k).mean(axis=(1, 3))
        noise = self.p.noise_c * self.rng.standard_normal(THERMAL_SHAPE)
        return PATTERN_REF_C + self.gain * (seen - PATTERN_REF_C) + self.offset_c + noise
