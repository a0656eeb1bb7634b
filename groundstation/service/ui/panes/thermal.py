"""The Thermal camera pane: the newest 32 x 24 frame (inferno over its own range) with its
range, or that there is no camera, or what the vehicle's app says is wrong with it."""

from __future__ import annotations

import numpy as np

from groundstation.service.ui.cockpit import Cockpit, Now
from protocols.appchannel import ThermalState

THERMAL_SCALE = 8  # 32 x 24 -> 256 x 192 on screen
NO_THERMAL_S = 3.0  # no frame for this long: "no thermal camera"


class ThermalPane:
    def __init__(self, cockpit: Cockpit) -> None:
        gui = cockpit.gui
        with gui.add_folder("Thermal camera"):
            self.image = gui.add_image(np.zeros((24 * THERMAL_SCALE, 32 * THERMAL_SCALE, 3), np.uint8), format="jpeg")
            self.text = gui.add_markdown("no thermal camera")
        self._frame_id: int | None = None

    def draw(self, now: Now) -> None:
        f, app = now.thermal, now.app
        if app is not None and app.thermal_state > ThermalState.STARTING:  # (an app's error, or one newer than ours)
            self.text.content = f"**camera fault: {app.thermal.replace('_', ' ')}** (the vehicle sends no frames)"
            return
        if f is None or now.thermal_age_s > NO_THERMAL_S:
            self.text.content = "**no thermal camera**" if f is None else f"no frame for {now.thermal_age_s:.0f} s"
            return
        if f.frame_id != self._frame_id and now.thermal_rgb is not None:  # (a new frame: 4 a second)
            self._frame_id = f.frame_id
            self.image.image = now.thermal_rgb
        self.text.content = (f"min **{f.min_c:.1f} °C** · max **{f.max_c:.1f} °C** · frame {f.frame_id} · "
                             f"{f.dropped} dropped")
