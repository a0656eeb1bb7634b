"""The Camera pane: the AI-deck's front camera live, the detector's boxes (thin, grey) and the
tracker's people (green, the target red, each with its id) drawn on it; its frame rate, the
detector's time and the frames dropped; Track (the largest person) and Stop, enabled as the state
allows; and the person a click on the picture picks (web/overlay.html writes the click's pixel
into `pick at`, which tracks the person there)."""

from __future__ import annotations

import cv2
import numpy as np

from groundstation.core.front_image import pixels
from groundstation.service.ui.cockpit import Cockpit, Now
from protocols.commands import TRACK, TRACK_STOP
from protocols.messages import Detections, FrontFrame

NO_CAMERA_S = 3.0
GREY, GREEN, RED = (200, 200, 200), (60, 220, 90), (255, 60, 60)
PICK_LABEL = "pick at (px)"  # the overlay finds the field by this label


def annotated(frame: FrontFrame, detections: Detections | None) -> np.ndarray | None:
    """The frame in RGB with its people drawn on it (None if it does not decode)."""
    grey = pixels(frame.format, frame.width, frame.height, frame.data)
    if grey is None:
        return None
    rgb = cv2.cvtColor(grey, cv2.COLOR_GRAY2RGB)
    if detections is None:
        return rgb
    for box in zip(detections.det_x0, detections.det_y0, detections.det_x1, detections.det_y1, strict=True):
        cv2.rectangle(rgb, *_corners(box), GREY, 1)
    for tid, x0, y0, x1, y1 in zip(detections.track_id, detections.track_x0, detections.track_y0,
                                   detections.track_x1, detections.track_y1, strict=True):
        colour = RED if tid == detections.target_id else GREEN
        a, b = _corners((x0, y0, x1, y1))
        cv2.rectangle(rgb, a, b, colour, 2)
        cv2.putText(rgb, f"{tid}", (a[0] + 2, max(10, a[1] - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1,
                    cv2.LINE_AA)
    return rgb


def _corners(box: tuple[float, float, float, float]) -> tuple[tuple[int, int], tuple[int, int]]:
    return (round(box[0]), round(box[1])), (round(box[2]), round(box[3]))


class CameraPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit = c = cockpit
        gui = c.gui
        with gui.add_folder("Front camera"):
            self.image = gui.add_image(np.zeros((324, 324, 3), np.uint8), format="jpeg")
            self.text = gui.add_markdown("no front camera")
            self.track = c.button("Track", lambda: c.api.command(TRACK), "follow the largest person in view")
            self.stop = c.button("Stop tracking", lambda: c.api.command(TRACK_STOP), "let the person go and hold")
            self.pick = c.control(gui.add_text(PICK_LABEL, "", hint="a click on a person in the picture"))
            self.pick.on_update(lambda _: self._picked())
        self._shown: np.ndarray | None = None  # the picture on the page (drawn once per frame for all)

    def _picked(self) -> None:
        try:
            u, v = (float(x) for x in self.pick.value.split(","))
        except ValueError:
            return  # (cleared, or not a pixel)
        self.cockpit.attempt(lambda: self.cockpit.api.command(TRACK, target="at", u_px=u, v_px=v))

    def draw(self, now: Now) -> None:
        stats, d = now.camera, now.detections
        if stats is None or not stats.connected:
            self.text.content = ("**no front camera**" if stats is None
                                 else f"**camera lost**: {stats.last_error or 'connecting'}")
        else:
            target = "" if d is None or d.target_id is None else f" · tracking **person {d.target_id}**"
            detector = "" if d is None else f" · {d.detector} {d.detector_ms:.0f} ms · {len(d.track_id)} in view"
            self.text.content = (f"{stats.uri} · {stats.fps:.0f} frames/s · {stats.dropped} dropped"
                                 f"{detector}{target}")
        if now.front_rgb is not None and now.front_rgb is not self._shown:
            self._shown = now.front_rgb
            self.image.image = now.front_rgb
        allowed = set(now.snapshot.allowed_commands) if now.snapshot is not None else set()
        mine = self.cockpit.mine
        self.track.disabled = not (mine and "track" in allowed and stats is not None and stats.connected)
        self.stop.disabled = not (mine and "track_stop" in allowed)
        self.pick.disabled = self.track.disabled
