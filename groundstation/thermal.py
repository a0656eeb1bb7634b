"""A thermal frame as a picture: colour-mapped over its own range (inferno: the hottest pixel the
brightest), for the UI's pane and for the logs' image channel alike."""

from __future__ import annotations

import cv2
import numpy as np

from protocols.messages import ThermalFrame


def thermal_rgb(frame: ThermalFrame, scale: int = 1) -> np.ndarray:
    """(height * scale, width * scale, 3) uint8 RGB, upscaled smoothly when scale > 1."""
    c = np.asarray(frame.celsius, dtype=np.float32).reshape(frame.height, frame.width)
    span = max(frame.max_c - frame.min_c, 1e-3)
    grey = np.clip((c - frame.min_c) / span * 255.0, 0, 255).astype(np.uint8)
    bgr = cv2.applyColorMap(grey, cv2.COLORMAP_INFERNO)
    if scale > 1:
        bgr = cv2.resize(bgr, (frame.width * scale, frame.height * scale), interpolation=cv2.INTER_CUBIC)
    return np.ascontiguousarray(bgr[:, :, ::-1])
