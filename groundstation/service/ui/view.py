"""The browser UI: viser on loopback behind the API (relay.py gives it the station's one URL), in
the API process, fed from that process's bus like every other consumer. The pose, the panes and
the lists read from the API (missions, parameters, logs) are drawn on threads of their own, each
on a fixed schedule from latest values; nothing here reaches the flight process but the API's
calls (and, for the emulated vehicle's ghost, the truth it serves)."""

from __future__ import annotations

import contextlib
import io
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

import numpy as np
import viser

from groundstation.core.mission.model import MissionError
from groundstation.core.mission.separation import planned
from groundstation.core.radio import RadioPlan
from groundstation.core.thermal import thermal_rgb
from groundstation.service.api.station import Fleet, Station
from groundstation.service.ui.camera_layer import CameraLayer
from groundstation.service.ui.client import ApiClient
from groundstation.service.ui.cockpit import FleetCard, Now
from groundstation.service.ui.console import Console
from groundstation.service.ui.panes.camera import annotated
from groundstation.service.ui.panes.faults import RESIDUALS_HZ, RESIDUALS_S, residual_series
from groundstation.service.ui.panes.thermal import THERMAL_SCALE
from groundstation.service.ui.relay import behind_relay
from groundstation.service.ui.scene import TRAIL_HZ, Scene, VehicleDrawing
from groundstation.service.ui.survey_layer import SurveyLayer
from protocols.messages import (
    AppHealth,
    Battery,
    CameraStats,
    Detections,
    DutyCycle,
    FaultResiduals,
    FaultStatus,
    FlightState,
    FrontFrame,
    LinkEvent,
    LinkHealth,
    MissionStatus,
    MotorCommandSent,
    RecorderStatus,
    SessionEvent,
    Setpoint,
    SurveyGrid,
    SurveyStatus,
    ThermalFrame,
)
from protocols.states import MissionState, SessionState

T = TypeVar("T")

# Drawn above the 30 Hz (pose) and 10 Hz (panes) a page must receive, for a late frame's sake.
POSE_HZ = 40.0
PANE_HZ = 12.5
PLOT_S = 60.0
PLOT_HZ = PANE_HZ  # (the altitude plot gains a sample at every refresh)
LISTS_HZ = 0.5  # stored missions, parameters and logs: API calls, not bus messages


class Feed:
    """One vehicle's part of the view: the series its panes plot, gathered from its bus, its latest
    values as a `Now`, and its drawing in the scene."""

    def __init__(self, station: Station, drawing: VehicleDrawing, tracks: bool) -> None:
        """`tracks`: draw the mission it flies in the scene (a fleet's vehicles; a single vehicle's
        plan is the editor's)."""
        self.station, self.drawing, self.tracks = station, drawing, tracks
        self._altitude: deque[tuple[float, float, float, float]] = deque(maxlen=int(PLOT_S * PLOT_HZ))
        self._residuals: deque[FaultResiduals] = deque(maxlen=int(RESIDUALS_S * RESIDUALS_HZ))
        self._thermal: tuple[int, np.ndarray] | None = None  # (frame id, as drawn)
        self._front: tuple[int, int, np.ndarray | None] | None = None  # (frame id, detections' frame id, as drawn)
        self._track_of: str | None = None  # the mission whose track is drawn
        self._unflown_of: str | None = None  # the fleet survey's part outlined as left unflown
        bus = station.bus
        bus.on(FlightState, self._sample, interval_s=1.0 / PLOT_HZ)
        bus.on(FlightState, drawing.add_trail_point, interval_s=1.0 / TRAIL_HZ)
        bus.on(FaultResiduals, self._residuals.append)
        bus.on(SessionEvent, self._armed)

    @property
    def id(self) -> str:
        return self.station.vehicle.id

    def _armed(self, ev: SessionEvent) -> None:
        """A new flight: the whole flight's trail starts again."""
        if ev.to_state == SessionState.ARMED and ev.from_state != SessionState.ARMED:
            self.drawing.new_flight()

    def _sample(self, fs: FlightState) -> None:
        sp = self.station.bus.latest(Setpoint)
        self._altitude.append((fs.t_ns / 1e9, fs.sep, fs.z, sp.target[2] if sp is not None else float("nan")))

    def now(self, fleet: tuple[FleetCard, ...]) -> Now:
        bus, flight = self.station.bus, self.station.flight
        thermal = bus.latest(ThermalFrame)
        if thermal is not None and (self._thermal is None or self._thermal[0] != thermal.frame_id):
            self._thermal = (thermal.frame_id, thermal_rgb(thermal, THERMAL_SCALE))
        frame, detections = bus.latest(FrontFrame), bus.latest(Detections)
        if frame is not None:
            seen = detections.frame_id if detections is not None else -1
            if self._front is None or self._front[:2] != (frame.frame_id, seen):
                self._front = (frame.frame_id, seen, annotated(frame, detections))
        series = np.array(self._altitude) if self._altitude else np.zeros((1, 4))
        holder = self.station.lease.holder
        return Now(
            snapshot=flight.status() if flight is not None else None, pilot=holder.pilot if holder else None,
            flight=bus.latest(FlightState),
            battery=bus.latest(Battery), duty=bus.latest(DutyCycle), fault=bus.latest(FaultStatus),
            health=bus.latest(LinkHealth), link_event=bus.latest(LinkEvent),
            mission=bus.latest(MissionStatus),
            thermal=thermal, thermal_age_s=(time.monotonic_ns() - thermal.t_ns) / 1e9 if thermal else float("inf"),
            thermal_rgb=self._thermal[1] if self._thermal else None, app=bus.latest(AppHealth),
            altitude=tuple(np.ascontiguousarray(series[:, i] - (series[-1, 0] if i == 0 else 0.0)) for i in range(4)),
            residuals=bus.latest(FaultResiduals), residual_series=residual_series(self._residuals),
            recorder=bus.latest(RecorderStatus),
            events=list(self.station.events),
            replay=self.station.replay.state() if self.station.replay is not None else None,
            survey=bus.latest(SurveyStatus), camera=bus.latest(CameraStats), detections=detections,
            front_rgb=self._front[2] if self._front else None, fleet=fleet, vehicle=self.id)

    def draw_state(self, emulated: bool) -> None:
        """Its motors, trail, ghost and mission's track (PANE_HZ)."""
        bus, flight = self.station.bus, self.station.flight
        truth = _quietly(flight.truth) if emulated and flight is not None else None
        self.drawing.draw_state(bus.latest(MotorCommandSent), bus.latest(FaultStatus), truth)
        if self.tracks:
            self._draw_track(bus.latest(MissionStatus), bus.latest(FlightState))
            self._draw_unflown(bus.latest(SurveyStatus), bus.latest(MissionStatus))

    def _draw_unflown(self, survey: SurveyStatus | None, status: MissionStatus | None) -> None:
        """The strip of its fleet-survey part, outlined while the survey's map says it left it."""
        left = survey is not None and status is not None and self.id in survey.unflown
        part = status.mission_id if left and status is not None else None
        if part == self._unflown_of:
            return
        self._unflown_of = part
        try:
            mission = None if part is None else self.station.store.get(part)
        except (KeyError, MissionError):
            mission = None
        if mission is None or not mission.surveys:
            self.drawing.draw_unflown(None)
            return
        self.drawing.draw_unflown(mission.surveys[0].polygon, max(w.z for w in mission.waypoints))

    def _draw_track(self, status: MissionStatus | None, fs: FlightState | None) -> None:
        """The mission it flies, from where it was when the mission was first seen, until it ends."""
        flying = status is not None and status.state in (MissionState.FLYING, MissionState.HOLDING)
        mission_id = status.mission_id if status is not None and flying else None
        if mission_id == self._track_of:
            return
        self._track_of = mission_id
        if mission_id is None or status is None or fs is None:
            self.drawing.draw_track(None)
            return
        try:
            mission = self.station.store.get(mission_id)
        except (KeyError, MissionError):
            self.drawing.draw_track(None)
            return
        track = planned(mission, (fs.x, fs.y, fs.z), from_leg=status.leg, roofs=self.station.world_roofs)
        self.drawing.draw_track(track.pos)

    def draw_pose(self) -> None:
        bus = self.station.bus
        self.drawing.draw_pose(bus.latest(FlightState), bus.latest(Setpoint))


class StationView:
    def __init__(self, station: Station, api_url: str, token: str | None, emulated: bool,
                 balloon_diameter_m: float, replay: bool = False, tls_cert: Path | None = None,
                 shadows: bool = True, fleet: Fleet | None = None, radios: tuple[RadioPlan, ...] = ()) -> None:
        """`fleet`: the stations of a fleet's vehicles, `station` (the one a page shows first) first;
        `radios`: the radios they share, as planned."""
        self.station, self.api_url, self.token, self.emulated = station, api_url, token, emulated
        stations = list(fleet) if fleet is not None and len(fleet) > 1 else [station]
        self.fleet = stations if len(stations) > 1 else []
        self.whole = fleet  # (what the shared radio's line is read from)
        self.tls_cert = tls_cert
        self.replay = replay
        self.radios = radios
        # viser prints a banner whatever `verbose` says, and stdout is the station's (scripts read its URL line).
        with contextlib.redirect_stdout(io.StringIO()):
            self.server, self.secret = behind_relay(
                lambda: viser.ViserServer(host="127.0.0.1", port=0, label="beavis-gs", verbose=False))
        self.server.request_share_url = lambda verbose=True: None  # type: ignore[method-assign]  # no tunnel, ever
        self.server.gui.configure_theme(show_share_button=False, show_logo=False, titlebar_content=None)
        self.server.scene.configure_default_lights(cast_shadow=shadows)
        self.server.initial_camera.position = (4.0, -4.0, 3.0)
        self.server.initial_camera.look_at = (0.0, 0.0, 1.0)
        self.scene = Scene(self.server, balloon_diameter_m, tuple((s.vehicle.id, s.vehicle.colour) for s in self.fleet))
        self.survey = SurveyLayer(self.server.scene)
        self.camera = CameraLayer(self.server.scene)
        drawings = list(self.scene.vehicles.values())
        self.feeds = {s.vehicle.id if self.fleet else "": Feed(s, d, bool(self.fleet))
                      for s, d in zip(stations, drawings, strict=True)}
        self.consoles: dict[int, Console] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        station.bus.on(SurveyGrid, self.survey.offer)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._threads = [threading.Thread(target=self._every, args=(POSE_HZ, self._pose), name="ui-pose", daemon=True),
                         threading.Thread(target=self._every, args=(PANE_HZ, self._refresh), name="ui-panes",
                                          daemon=True),  # (a slow pane refresh never holds up the pose)
                         threading.Thread(target=self._every, args=(LISTS_HZ, self._refresh_lists), name="ui-lists",
                                          daemon=True)]
        for t in self._threads:
            t.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    def _connect(self, client: viser.ClientHandle) -> None:
        console = Console(client, ApiClient(self.api_url, self.token, self.tls_cert, tuple(self.feeds)), self.scene,
                          self.emulated, self.replay)
        with self._lock:
            self.consoles[client.client_id] = console

    def _disconnect(self, client: viser.ClientHandle) -> None:
        """A page closed, or stopped answering the relay's pings: its leases go with it."""
        with self._lock:
            console = self.consoles.pop(client.client_id, None)
        if console is not None:
            for vehicle, feed in self.feeds.items():
                feed.station.pilot_gone(console.api.leases.get(vehicle), "closed the page or stopped answering")
            console.api.close()

    def _refresh(self) -> None:
        """The panes and the slower parts of the scene (PANE_HZ)."""
        with self._lock:
            consoles = list(self.consoles.values())
        cards = tuple(_card(s) for s in self.fleet)
        radio = self._radio()
        nows = {v: replace(self.feeds[v].now(cards), radio=radio) for v in self._shown(consoles)}
        for vehicle, feed in self.feeds.items():
            _quietly(lambda feed=feed: feed.draw_state(self.emulated))  # type: ignore[misc]
            if vehicle not in nows:  # (a vehicle no page shows moves at the panes' rate: a third of the traffic)
                feed.draw_pose()
        world = nows[next(iter(self.feeds))]
        self.scene.draw_world(world.snapshot)
        flying = world.mission is not None and world.mission.state in (MissionState.FLYING, MissionState.HOLDING)
        surveying = world.survey is not None and flying
        self.survey.draw(world.snapshot.roofs if world.snapshot is not None else (), world.flight, surveying)
        self.camera.draw(world.snapshot is not None and world.snapshot.camera_uri is not None, world.detections,
                         world.flight)
        for console in consoles:
            now = nows.get(console.api.shown)
            if now is not None:
                console.draw(now, self.scene.vehicles[console.api.shown].position)

    def _radio(self) -> str:
        """A line per shared radio: who is on it, what was planned, what they take now."""
        if self.whole is None:
            return ""
        lines = []
        for plan in self.radios:
            taken = self.whole.radio_taken(plan.vehicles)
            rate = "" if plan.thermal_every == 1 else f", thermal one frame in {plan.thermal_every}"
            now = "" if taken is None else f"; {100 * taken:.0f} % now"
            lines.append(f"one radio for {', '.join(plan.vehicles)}: {100 * plan.planned_share:.0f} % of 250 kbps "
                         f"planned{rate}{now}")
        return "\n".join(lines)

    def _shown(self, consoles: list[Console]) -> set[str]:
        """The vehicles some page shows, and the first always (the world's layers are drawn from it)."""
        return {next(iter(self.feeds)), *(c.api.shown for c in consoles)} & self.feeds.keys()

    def _pose(self) -> None:
        """The poses of the vehicles some page shows."""
        with self._lock:
            consoles = list(self.consoles.values())
        for vehicle in self._shown(consoles):
            self.feeds[vehicle].draw_pose()

    def _refresh_lists(self) -> None:
        with self._lock:
            consoles = list(self.consoles.values())
        for console in consoles:
            console.refresh_lists()

    def _every(self, hz: float, draw: Callable[[], object]) -> None:
        """`draw` at `hz` on a fixed schedule (a slow draw delays the next, never the rate after)."""
        period = 1.0 / hz
        due = time.monotonic()
        while True:
            due += period
            now = time.monotonic()
            if due < now - period:  # more than a period behind: start the schedule again
                due = now
            if self._stop.wait(max(0.0, due - now)):
                return
            _quietly(draw)

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=5.0)
        with self._lock:
            for console in self.consoles.values():
                console.api.close()
        self.server.stop()


def _card(station: Station) -> FleetCard:
    """A fleet's vehicle as its list shows it, from its bus (no call to its flight process)."""
    bus, holder = station.bus, station.lease.holder
    event, health, fault = bus.latest(SessionEvent), bus.latest(LinkHealth), bus.latest(FaultStatus)
    failed = fault.motor if fault is not None and fault.detected else None
    link = "no link yet" if health is None else "LINK LOST" if not health.connected else (
        f"{health.down_pps:.0f} pkt/s, {100 * health.radio_share:.0f} % of the radio")
    return FleetCard(station.vehicle.id, station.vehicle.colour,
                     event.to_state if event is not None else SessionState.DISCONNECTED, bus.latest(Battery), link,
                     "no fault" if failed is None else f"MOTOR {failed} FAILED", holder.pilot if holder else None)


def _quietly(fn: Callable[[], T]) -> T | None:
    """A refresh that fails (the flight process restarting, a browser gone mid-draw) draws next time."""
    try:
        return fn()
    except Exception:  # noqa: BLE001 - the UI must outlive any one frame
        return None
