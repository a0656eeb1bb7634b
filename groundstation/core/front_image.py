"""A front-camera frame's pixels: the deck's JPEG or raw 8-bit greyscale bytes as an array, one
decoder for the camera link (which checks every frame), the tracker and the camera pane."""

from __future__ import annotations

import cv2
import numpy as np


def pixels(fmt: str, width: int, height: int, data: bytes) -> np.ndarray | None:
    """The frame's greyscale pixels (height x width, uint8), or None if they do not decode to that."""
    if fmt == "raw":
        if len(data) != width * height:
            return None
        return np.frombuffer(data, np.uint8).reshape(height, width)
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
    return decoded if decoded is not None and decoded.shape == (height, width) else None
