"""The Station pane (Vehicle): this browser's view settings (the whole flight's trail, beside the
last minute's every page shows) and what the station is connected to and writes to."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import viser

from groundstation.service.ui.cockpit import Cockpit, Now
from groundstation.service.ui.scene import Scene

WHOLE_TRAIL_S = 1.0  # the whole trail is sent again this often at most (it is the longest thing drawn)


class StationPane:
    def __init__(self, cockpit: Cockpit, scene: Scene) -> None:
        self.scene = scene
        gui = cockpit.gui
        with gui.add_folder("Station"):
            self.whole = gui.add_checkbox("whole flight's trail", initial_value=False,
                                          hint="the trail since arming, not only the last minute")
            self.facts = gui.add_markdown("")
        self.client = cockpit.client
        self._colour = next(iter(scene.vehicles.values())).trail_colour
        self.trail = self._whole(self._colour)
        self._sent = 0.0

    def _whole(self, colour: tuple[int, int, int]) -> viser.LineSegmentsHandle:
        """The whole flight's trail in `colour` (a handle of that name replaces the one before)."""
        return self.client.scene.add_line_segments("/trail_whole", np.zeros((1, 2, 3)), colour, thickness=2.0,
                                                   thickness_units="screen", visible=False)

    def draw(self, now: Now) -> None:
        if self.whole.value and time.monotonic() - self._sent >= WHOLE_TRAIL_S:
            self._sent = time.monotonic()
            drawing = self.scene.vehicles[now.vehicle]
            segments = drawing.whole_trail()
            if drawing.trail_colour != self._colour:  # (another of a fleet's vehicles shown)
                self._colour = drawing.trail_colour
                self.trail = self._whole(self._colour)
            if segments is not None:
                self.trail.points = segments
        self.trail.visible = bool(self.whole.value)
        uri = now.health.uri if now.health else now.link_event.uri if now.link_event else "no link yet"
        kind = "" if now.snapshot is None else " (the emulated vehicle)" if now.snapshot.emulated else " (a vehicle)"
        logs = "not recording" if now.recorder is None else f"logs in `{Path(now.recorder.file).parent}`"
        self.facts.content = f"link `{uri}`{kind}  \n{logs}"
