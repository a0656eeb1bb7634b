"""One browser's cockpit: the EMERGENCY STOP, the lease and the camera above four tabs
(QGroundControl's Fly / Plan / Analyze views, for this vehicle): **Fly** (commands, the flight's
numbers, battery, altitude, duty cycle, thermal camera, faults, link, and the emulated world's
injections), **Plan** (the mission editor and the stored missions), **Logs** (logs, reports,
export, recovery) and **Vehicle** (parameters, the station); a replay's controls above them all.
The plan stays in the scene on every tab; the status bar (`web/overlay.html`) stays on top of
every one. Controls act through the REST API with this browser's own lease; an observer sees
everything and its controls stay disabled."""

from __future__ import annotations

import threading
import time

import numpy as np
import viser

from groundstation.service.ui.camera import CameraPresets
from groundstation.service.ui.client import ApiClient
from groundstation.service.ui.cockpit import Cockpit, Listed, Now, Pane
from groundstation.service.ui.panes.altitude import AltitudePane
from groundstation.service.ui.panes.battery import BatteryPane
from groundstation.service.ui.panes.camera import CameraPane
from groundstation.service.ui.panes.commands import CommandsPane
from groundstation.service.ui.panes.duty import DutyPane
from groundstation.service.ui.panes.faults import FaultsPane
from groundstation.service.ui.panes.fleet import FleetPane
from groundstation.service.ui.panes.flight import FlightPane
from groundstation.service.ui.panes.inject import InjectPane
from groundstation.service.ui.panes.link import LinkPane
from groundstation.service.ui.panes.logs import LogsPane
from groundstation.service.ui.panes.mission import MissionPane
from groundstation.service.ui.panes.parameters import ParametersPane
from groundstation.service.ui.panes.replay import ReplayPane
from groundstation.service.ui.panes.station import StationPane
from groundstation.service.ui.panes.survey import SurveyPane
from groundstation.service.ui.panes.thermal import ThermalPane
from groundstation.service.ui.scene import Scene
from protocols.commands import EMERGENCY_STOP, LAND, RETURN_HOME, CommandSpec

GROUPS = {  # a group command's button verb, and what its confirmation says it does
    EMERGENCY_STOP.name: ("Stop", "Motors off at once, every one floats:"),
    LAND.name: ("Land", "Each lands where it is:"),
    RETURN_HOME.name: ("Return", "Each flies back to its recovery point and lands:")}

TABS = ("Fly", "Plan", "Logs", "Vehicle")


class Console:
    """The cockpit of one connected browser."""

    def __init__(self, client: viser.ClientHandle, api: ApiClient, scene: Scene, emulated: bool,
                 replay: bool = False) -> None:
        """A fleet's (`api.vehicles`, more than one) panes show the vehicle chosen in its Fleet pane."""
        self.client, self.api = client, api
        self.fleet = api.vehicles if len(api.vehicles) > 1 else ()
        self.cockpit = c = Cockpit(client, api)
        gui = client.gui
        self.stop = gui.add_button("EMERGENCY STOP", color="red", hint="motors off and disarmed at once: BEAVIS floats"
                                   + (" (the vehicle shown)" if self.fleet else ""))
        self.stop.on_click(lambda _: c.attempt(lambda: api.command(EMERGENCY_STOP)))
        self.stop_all = gui.add_button("STOP ALL", color="red", visible=bool(self.fleet),
                                       hint="every vehicle's motors off at once, once confirmed")
        self.stop_all.on_click(lambda _: self.confirm_group(EMERGENCY_STOP))
        self.lease = gui.add_markdown("observing")
        self.take = gui.add_button("Take control", hint="take the pilot lease (the pilot who holds it is told)"
                                   + (": every vehicle's" if self.fleet else ""))
        self.take.on_click(lambda _: c.attempt(api.take_over))
        self.camera = CameraPresets(c, scene)
        self.replay = ReplayPane(c) if replay else None  # (above the tabs: in a replay it is the one control)
        tabs = gui.add_tab_group()
        fly, plan, logs, vehicle = (tabs.add_tab(name) for name in TABS)
        with plan:
            self.mission = MissionPane(c)
        with fly:
            listing: list[Pane] = [FleetPane(c, self.show, self.confirm_group, self.fleet)] if self.fleet else []
            self.commands = CommandsPane(c, self.mission.editor)
            panes: list[Pane] = [*listing, self.commands, FlightPane(c), BatteryPane(c), AltitudePane(c), DutyPane(c),
                                 ThermalPane(c), CameraPane(c), SurveyPane(c), FaultsPane(c), LinkPane(c)]
            if emulated:
                panes.append(InjectPane(c))
        with logs:
            self.logs = LogsPane(c)
        with vehicle:
            self.params = ParametersPane(c)
            self.station = StationPane(c, scene)
        self.panes: list[Pane] = [*panes, self.mission, self.logs, self.params, self.station,
                                  *([self.replay] if self.replay else [])]
        self.listed: list[Listed] = [self.commands, self.mission, self.params, self.logs]
        self._seen_t_ns = time.monotonic_ns()  # events before this browser came are history, not news
        if self.replay is not None and self.replay.mission is not None:
            self.mission.editor.show(self.replay.mission)  # (the flight's plan in the scene, as it was flown)

    def show(self, vehicle: str) -> None:
        """Every pane (and every command but the group's) about `vehicle` from now on."""
        self.api.show(vehicle)
        threading.Thread(target=self.refresh_lists, name="ui-shown", daemon=True).start()  # (its lists at once)

    def confirm_group(self, spec: CommandSpec) -> None:
        """`spec` (land, return, emergency stop) for every vehicle, once the pilot confirms, naming each."""
        targets, (verb, says) = self.fleet, GROUPS[spec.name]
        with self.client.gui.add_modal("STOP ALL" if spec is EMERGENCY_STOP else f"{verb} all") as modal:
            self.client.gui.add_markdown(f"{says} **{', '.join(targets)}**.")
            go = self.client.gui.add_button(f"{verb} {', '.join(targets)}", color="red")
            cancel = self.client.gui.add_button("Cancel")

        def carry_out(_: object) -> None:
            modal.close()
            self.cockpit.attempt(lambda: self.api.group(spec, targets))

        go.on_click(carry_out)
        cancel.on_click(lambda _: modal.close())

    def refresh_lists(self) -> None:
        """What is read from the API rather than the bus (every few seconds, on a thread of its own)."""
        for pane in self.listed:
            self.cockpit.attempt(pane.refresh)

    def draw(self, now: Now, vehicle: np.ndarray) -> None:
        c = self.cockpit
        mine = now.pilot is not None and now.pilot == self.api.pilot and self.api.is_pilot and now.replay is None
        c.mine = mine
        self.lease.content = "**pilot** (you hold the lease)" if mine else (
            f"observing: **{now.pilot}** holds the lease" if now.pilot else "observing: nobody holds the lease")
        if now.replay is not None:
            self.lease.content = "**REPLAY**: a recorded flight, no vehicle; every command is refused"
        self.take.visible = not mine and now.replay is None
        self.stop.disabled = not mine
        self.stop_all.disabled = not mine
        for control in c.controls:
            control.disabled = not mine
        for ev in (e for e in now.events if e.t_ns > self._seen_t_ns):
            c.toasts.event(ev)
            self._seen_t_ns = ev.t_ns
        for pane in self.panes:
            pane.draw(now)
        self.camera.draw(now, vehicle)

