"""A thermal frame as a picture: colour-mapped over its own range (inferno: the hottest pixel the
brightest), for the UI's pane and for the logs' image channel alike."""

from __future__ import annotations

import cv2
import numpy as np

from protocols.messages import ThermalFrame

# OpenCV's inferno map as a table, read once: cv2.applyColorMap builds its table on every call,
# which cost a third of a millisecond a frame, more than the rest of a frame's recording.
_INFERNO_RGB = cv2.applyColorMap(np.arange(256, dtype=np.uint8).reshape(16, 16), cv2.COLORMAP_INFERNO
                                 ).reshape(256, 3)[:, ::-1].copy()


def thermal_rgb(frame: ThermalFrame, scale: int = 1) -> np.ndarray:
    """(height * scale, width * scale, 3) uint8 RGB, upscaled smoothly when scale > 1."""
    c = np.asarray(frame.celsius, dtype=np.float32).reshape(frame.height, frame.width)
    span = max(frame.max_c - frame.min_c, 1e-3)
    grey = np.clip((c - frame.min_c) / span * 255.0, 0, 255).astype(np.uint8)
    rgb = _INFERNO_RGB[grey]
    if scale > 1:
        rgb = cv2.resize(rgb, (frame.width * scale, frame.height * scale), interpolation=cv2.INTER_CUBIC)
    return rgb
