"""The live survey in the 3D scene every browser shares: the growing thermal map draped on the
floor and on the tops of the roofs the station knows of (each cut to its outline, at its height),
and the live frame's footprint outlined on what is below the vehicle. Drawn from the bus's
`SurveyGrid` (once a second) and the pose."""

from __future__ import annotations

import numpy as np
import viser

from groundstation.core.mapping.products import colour_range, shade
from groundstation.core.mission.survey import footprint_corners
from protocols.messages import FlightState, SurveyGrid
from protocols.status import RoofOutline
from protocols.world import covers

ALPHA = 235
LIFT_M = 0.004  # above the surface it drapes, so that it is not hidden in it
FOOTPRINT_COLOUR = (0, 220, 255)


def map_rgba(grid: SurveyGrid) -> tuple[np.ndarray, tuple[float, float, float]]:
    """The map as an RGBA image, row 0 at the top (+y), unseen cells clear; and the colour scale
    (low end, knee, high end: the survey PNG's)."""
    values = np.array(grid.values, dtype=float).reshape(grid.height, grid.width)
    scale = colour_range(values)
    rgba = np.zeros((grid.height, grid.width, 4), np.uint8)
    rgba[..., :3] = shade(np.nan_to_num(values, nan=scale[0]), *scale)
    rgba[..., 3] = np.where(np.isfinite(values), ALPHA, 0)
    return rgba[::-1].copy(), scale


class SurveyLayer:
    def __init__(self, scene: viser.SceneApi) -> None:
        self._scene = scene
        self._images: list[viser.ImageHandle] = []
        self._shown_t = -1
        self.latest: SurveyGrid | None = None  # the newest thermal layer
        self.range_c: tuple[float, float, float] | None = None
        self._footprint = scene.add_line_segments("/survey/footprint", np.zeros((4, 2, 3)), FOOTPRINT_COLOUR,
                                                  thickness=3.0, thickness_units="screen", visible=False)

    def offer(self, grid: SurveyGrid) -> None:
        """A grid from the bus (the height layer is not drawn)."""
        if grid.layer == "thermal":
            self.latest = grid

    def draw(self, roofs: tuple[RoofOutline, ...], fs: FlightState | None, surveying: bool) -> None:
        grid = self.latest
        if grid is not None and grid.t_ns != self._shown_t:
            self._shown_t = grid.t_ns
            self._drape(grid, roofs)
        self._footprint.visible = surveying and fs is not None
        if surveying and fs is not None:
            c = footprint_corners(fs.x, fs.y, fs.yaw, max(fs.sep, 0.05))
            z = fs.z - fs.sep + 2 * LIFT_M
            pts = np.column_stack([c, np.full(4, z)])
            self._footprint.points = np.stack([pts, np.roll(pts, -1, axis=0)], axis=1)

    def _drape(self, grid: SurveyGrid, roofs: tuple[RoofOutline, ...]) -> None:
        rgba, self.range_c = map_rgba(grid)
        for image in self._images:
            image.remove()
        w, h = grid.width * grid.cell_m, grid.height * grid.cell_m
        self._images = [self._scene.add_image("/survey/map", rgba, w, h, position=(grid.x0 + w / 2, grid.y0 + h / 2,
                                                                                     LIFT_M), receive_shadow=False,
                                              cast_shadow=False)]
        xs = grid.x0 + (np.arange(grid.width) + 0.5) * grid.cell_m
        ys = (grid.y0 + (np.arange(grid.height) + 0.5) * grid.cell_m)[::-1]  # (the image's rows, top first)
        gx, gy = np.meshgrid(xs, ys)
        for i, roof in enumerate(roofs):
            on = covers(roof.corners, gx, gy)
            if not on.any():
                continue
            rows, cols = np.flatnonzero(on.any(axis=1)), np.flatnonzero(on.any(axis=0))
            r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            top = rgba[r0:r1, c0:c1].copy()
            top[..., 3] = np.where(on[r0:r1, c0:c1], top[..., 3], 0)
            cx, cy = (xs[c0] + xs[c1 - 1]) / 2, (ys[r0] + ys[r1 - 1]) / 2
            self._images.append(self._scene.add_image(
                f"/survey/roof{i}", top, (c1 - c0) * grid.cell_m, (r1 - r0) * grid.cell_m,
                position=(float(cx), float(cy), roof.height_m + LIFT_M), receive_shadow=False, cast_shadow=False))
