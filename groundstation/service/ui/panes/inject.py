"""The Inject pane (the emulated vehicle only): what the simulated world can be made to do to the
vehicle (a motor failing, a gust, a cut link, a box or a warm patch below, a person walking in
front of the camera), through the API's
`/inject` as any client's would go."""

from __future__ import annotations

import math

from groundstation.service.ui.cockpit import Cockpit, Now

PATCH_M = 0.5  # the side of what is put under the vehicle
PATCH_S = 60.0  # and for how long


class InjectPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit = cockpit
        api, gui = cockpit.api, cockpit.gui
        with gui.add_folder("Inject (simulator)", expand_by_default=False):
            self.motor = cockpit.control(gui.add_dropdown("motor", ("1", "2", "3", "4")))
            cockpit.button("Fail motor", lambda: api.fail_motor(int(self.motor.value)))
            cockpit.button("Motors healthy", api.motors_healthy)
            cockpit.button("Gust 1.5 m/s", lambda: api.gust(1.5, 0.0))
            cockpit.button("Cut the link 1 s", lambda: api.cut_link(1.0))
            cockpit.button("Box below (0.3 m)", lambda: self._below(0.3, None),
                           "a 0.5 m square box 0.3 m high under the vehicle for a minute: what the ToF sees")
            cockpit.button("Warm patch below (45 °C)", lambda: self._below(0.0, 45.0),
                           "a 0.5 m square at 45 °C under the vehicle for a minute: what the thermal camera sees")
            cockpit.button("Person walking across", self._person,
                           "a person 2.5 m ahead of the vehicle walking 6 m across its view at 0.8 m/s: what the front "
                           "camera sees")

    def _below(self, top_m: float, temp_c: float | None) -> None:
        """A square under the vehicle for a minute."""
        x, y, _ = self.cockpit.api.vehicle().position_m
        h = PATCH_M / 2
        self.cockpit.api.obstacle(x - h, x + h, y - h, y + h, top_m=top_m, duration_s=PATCH_S, temp_c=temp_c)

    def _person(self) -> None:
        """Person 1, 2.5 m ahead and a metre to the right, walking leftwards across the view."""
        v = self.cockpit.api.vehicle()
        x, y, _ = v.position_m
        yaw = math.radians(v.yaw_deg)
        ahead, right = (math.cos(yaw), math.sin(yaw)), (math.sin(yaw), -math.cos(yaw))
        sx, sy = x + 2.5 * ahead[0] + right[0], y + 2.5 * ahead[1] + right[1]
        self.cockpit.api.person(sx, sy, math.degrees(yaw) + 90.0, 0.8, 6.0)

    def draw(self, now: Now) -> None:
        pass  # (nothing it shows changes)
