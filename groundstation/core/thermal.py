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


def inferno(celsius: np.ndarray, lo_c: float, hi_c: float) -> np.ndarray:
    """Temperatures as inferno RGB (uint8, a channel axis added) over lo_c..hi_c."""
    grey = np.clip((celsius - lo_c) / max(hi_c - lo_c, 1e-3) * 255.0, 0, 255).astype(np.uint8)
    return _INFERNO_RGB[grey]


def thermal_rgb(frame: ThermalFrame, scale: int = 1) -> np.ndarray:
    """(height * scale, width * scale, 3) uint8 RGB, upscaled smoothly when scale > 1."""
    c = np.asarray(frame.celsius, dtype=np.float32).reshape(frame.height, frame.width)
    rgb = inferno(c, frame.min_c, frame.max_c)
    if scale > 1:
        rgb = cv2.resize(rgb, (frame.width * scale, frame.height * scale), interpolation=cv2.INTER_CUBIC)
    return rgb
