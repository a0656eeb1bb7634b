"""The front camera in the 3D scene every browser shares: its field of view as a frustum on the
vehicle (where there is a camera), and where the station thinks the person it tracks is (from the
target's box and the estimate: the follow law's own reading, tracking.follow)."""

from __future__ import annotations

import math
import time

import numpy as np
import viser

from groundstation.core.tracking.follow import follow
from protocols.cpx import HM01B0_FOV_DEG
from protocols.messages import Detections, FlightState

FRUSTUM_M = 1.0  # drawn this deep
STALE_S = 1.0  # a target's box older than this is not drawn
PERSON_COLOUR = (255, 60, 60)


def frustum_segments(depth_m: float = FRUSTUM_M) -> np.ndarray:
    """The camera's pyramid in the vehicle's frame (x ahead, z up): four edges and the far rectangle."""
    h = depth_m * math.tan(math.radians(HM01B0_FOV_DEG) / 2.0)
    corners = [(depth_m, s * h, t * h) for s, t in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    edges = [((0.0, 0.0, 0.0), c) for c in corners] + [(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    return np.array(edges, dtype=float)


class CameraLayer:
    def __init__(self, s: viser.SceneApi) -> None:
        self.frustum = s.add_line_segments("/vehicle/front_camera", frustum_segments(), (120, 120, 130),
                                           thickness=1.5, thickness_units="screen", visible=False)
        self.person = s.add_cylinder("/tracked", radius=0.2, height=1.7, color=PERSON_COLOUR, opacity=0.35,
                                     visible=False)
        self.label = s.add_label("/tracked/label", "tracked person", position=(0.0, 0.0, 1.0), visible=False)

    def draw(self, has_camera: bool, d: Detections | None, fs: FlightState | None) -> None:
        self.frustum.visible = has_camera
        box = _target_box(d)
        fresh = d is not None and (time.monotonic_ns() - d.t_ns) / 1e9 < STALE_S
        shown = box is not None and fs is not None and fresh
        self.person.visible = self.label.visible = shown
        if not shown or d is None or box is None or fs is None:
            return
        go = follow(box, d.width, d.height, (fs.x, fs.y, fs.z, fs.yaw))
        x, y = go.person_xy(fs.x, fs.y)
        self.person.position = (x, y, 0.85)
        self.label.text = f"person {d.target_id}, about {go.distance_m:.1f} m (estimated)"


def _target_box(d: Detections | None) -> tuple[float, float, float, float] | None:
    if d is None or d.target_id is None or d.target_id not in d.track_id:
        return None
    i = d.track_id.index(d.target_id)
    return d.track_x0[i], d.track_y0[i], d.track_x1[i], d.track_y1[i]
