"""One browser's view of the scene: the camera presets (follow in flight, the default: free on the
ground, following once off it, the take-off view back at touchdown; follow; top-down; free) and
the vehicle's marker, a halo kept at a size that reads however far the camera is."""

from __future__ import annotations

import numpy as np

from groundstation.service.ui.cockpit import Cockpit, Now
from groundstation.service.ui.scene import Scene

CAMERAS = ("follow in flight", "follow", "top-down", "free")
IN_FLIGHT_SEP_M = 0.15  # off the floor by this much: in flight, for the camera
TOP_DOWN_M = np.array([0.0, -0.3, 5.0])  # (a little south of straight above: the view keeps north up)
MARKER_RAD = 0.035  # the marker's radius as seen (about 27 px of a 768 px high page at viser's 75 degrees)
MARKER_COLOUR = (240, 120, 0)


class CameraPresets:
    def __init__(self, cockpit: Cockpit, scene: Scene) -> None:
        self.client = cockpit.client
        self.preset = cockpit.gui.add_dropdown("camera", CAMERAS, initial_value=CAMERAS[0],
                                               hint="follow in flight: free on the ground, following once off it")
        self.marker = self.client.scene.add_icosphere("/marker", radius=1.0, color=MARKER_COLOUR, opacity=0.35,
                                                      visible=False)
        self._centre_m = np.array(scene.balloon_centre_m)
        self._balloon_r = scene.balloon_radius_m
        self._view_at_takeoff: tuple[np.ndarray, np.ndarray] | None = None  # (camera position, look-at)

    def draw(self, now: Now, vehicle: np.ndarray) -> None:
        """Following keeps the user's view of the vehicle, moved with it; in "follow in flight" the
        view the user had at take-off comes back at touchdown."""
        cam = self.client.camera
        if cam.update_timestamp == 0.0:
            return  # (the page has not said where its camera is yet)
        mode = self.preset.value
        flying = now.snapshot is not None and now.snapshot.separation_m > IN_FLIGHT_SEP_M
        if mode == "follow in flight" and flying != (self._view_at_takeoff is not None):
            if flying:
                self._view_at_takeoff = (cam.position, cam.look_at)
            else:
                assert self._view_at_takeoff is not None
                (cam.position, cam.look_at), self._view_at_takeoff = self._view_at_takeoff, None
        if mode == "follow" or (mode == "follow in flight" and flying):
            cam.position, cam.look_at = cam.position - cam.look_at + vehicle, vehicle
        elif mode == "top-down":
            cam.position, cam.look_at = vehicle + TOP_DOWN_M, vehicle
        self._draw_marker(vehicle + self._centre_m, float(np.linalg.norm(np.asarray(cam.position) - vehicle)))

    def _draw_marker(self, at: np.ndarray, distance_m: float) -> None:
        """A halo round the balloon where the balloon would look smaller than it, scaled with the
        camera's distance so that its size on screen stays."""
        radius = round(MARKER_RAD * distance_m, 2)
        shown = radius > self._balloon_r
        if shown:
            self.marker.position = at
            if radius != self.marker.radius:
                self.marker.radius = radius
        self.marker.visible = shown
