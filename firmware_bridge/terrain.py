"""The floor height map under the vehicles: a flat floor at z = 0 plus boxes (furniture, roofs, the
paper's acrylic sheet) that may appear at a given time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    top_m: float  # height of the box's top above the floor
    appears_s: float = 0.0  # time the box is put in place
    removed_s: float = float("inf")


class Terrain:
    """Height of whatever is under (x, y) at time t."""

    def __init__(self, boxes: list[Box] | tuple[Box, ...] = ()) -> None:
        self.boxes = tuple(boxes)

    def height(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        h = np.zeros_like(x)
        for b in self.boxes:
            if b.appears_s <= t < b.removed_s:
                inside = (x >= b.x_min) & (x <= b.x_max) & (y >= b.y_min) & (y <= b.y_max)
                h = np.where(inside, np.maximum(h, b.top_m), h)
        return h
