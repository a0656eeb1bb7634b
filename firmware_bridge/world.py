"""The world file's roofs and leaks (protocols.world) as the surfaces the emulated ToF and thermal
camera see."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_bridge.terrain import Box, Surface, Terrain
from protocols.world import Roof, World

LEAK_RISE_M = 0.001  # a leak's patch sits this far above its roof, so that the camera sees it and not the roof


@dataclass(frozen=True)
class _Prism:
    """A roof as the terrain sees it: Box's interface over a polygon (a box roof is a Box)."""

    roof: Roof
    top_m: float
    temp_c: float | None
    appears_s: float = 0.0
    removed_s: float = float("inf")  # (a world's roofs stand for the whole flight)

    @property
    def outline(self) -> list[tuple[float, float]]:
        return self.roof.corners()

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        xs, ys = zip(*self.roof.corners(), strict=True)
        return min(xs), min(ys), max(xs), max(ys)

    def there(self, t: float) -> bool:
        return True

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.roof.covers(x, y)


def terrain(world: World) -> Terrain:
    """The surfaces the ToF and the camera see: each roof, its leaks just above it, the ground."""
    surfaces: list[Surface] = []
    for roof in world.roofs:
        if roof.box is not None:
            x0, y0, x1, y1 = roof.box
            surfaces.append(Box(x0, x1, y0, y1, roof.height_m, temp_c=roof.temp_c))
        else:
            surfaces.append(_Prism(roof, roof.height_m, roof.temp_c))
        for leak in roof.leaks:
            h = leak.size_m / 2.0
            surfaces.append(Box(leak.x - h, leak.x + h, leak.y - h, leak.y + h, roof.height_m + LEAK_RISE_M,
                                temp_c=leak.temp_c))
    return Terrain(surfaces, floor_c=world.ground_c)
