"""The Altitude pane: separation from what lies below (the ToF), height and its setpoint over the
last 60 s."""

from __future__ import annotations

import numpy as np
from viser import uplot

from groundstation.service.ui.cockpit import Cockpit, Now


class AltitudePane:
    def __init__(self, cockpit: Cockpit) -> None:
        gui = cockpit.gui
        with gui.add_folder("Altitude"):
            zero = np.zeros(1)
            series: tuple[uplot.Series, ...] = ({"label": "t (s)"}, {"label": "separation (m)", "stroke": "red"},
                      {"label": "height (m)", "stroke": "blue"},
                      {"label": "setpoint (m)", "stroke": "orange", "dash": (5.0, 5.0)})
            self.plot = gui.add_uplot((zero, zero, zero, zero), series, scales={"x": {"time": False}}, aspect=2.0)

    def draw(self, now: Now) -> None:
        if now.altitude:
            self.plot.data = now.altitude
