"""What every pane of one browser's cockpit is given and draws: `Now` (the station's latest values,
gathered once per refresh for every browser), `Cockpit` (this browser's page, API client and
toasts) and the one interface a pane has (`Pane`: built under its tab, drawn at the panes' rate;
`Listed`: also refreshed from the API every few seconds)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, TypeVar

import numpy as np
import viser

from groundstation.service.ui.client import ApiClient, Refused
from groundstation.service.ui.toasts import Toasts
from protocols.messages import (
    AppHealth,
    Battery,
    CameraStats,
    Detections,
    DutyCycle,
    FaultResiduals,
    FaultStatus,
    FlightState,
    LinkEvent,
    LinkHealth,
    MissionStatus,
    RecorderStatus,
    SessionEvent,
    SurveyStatus,
    ThermalFrame,
)
from protocols.status import ReplayState, VehicleSnapshot


@dataclass(frozen=True)
class FleetCard:
    """One of a fleet's vehicles as the fleet list shows it, from its station's bus."""

    vehicle: str
    colour: str
    state: str
    battery: Battery | None
    link: str
    fault: str
    pilot: str | None


Series = tuple[tuple[str, ...], tuple[np.ndarray, ...]]  # (the statistics' names, (t, each over its threshold...))


@dataclass
class Now:
    """What the panes draw, gathered once per refresh for every browser."""

    snapshot: VehicleSnapshot | None = None
    pilot: str | None = None  # who holds the lease
    flight: FlightState | None = None
    battery: Battery | None = None
    duty: DutyCycle | None = None
    fault: FaultStatus | None = None
    health: LinkHealth | None = None
    link_event: LinkEvent | None = None
    mission: MissionStatus | None = None
    thermal: ThermalFrame | None = None
    thermal_age_s: float = math.inf
    thermal_rgb: np.ndarray | None = None  # the frame as drawn (once for every browser)
    app: AppHealth | None = None  # the vehicle's app: its thermal camera's state, malformed packets
    altitude: tuple[np.ndarray, ...] = ()  # (t, separation, height, setpoint) over the last 60 s
    residuals: FaultResiduals | None = None
    recorder: RecorderStatus | None = None
    residual_series: dict[str, Series] = field(default_factory=dict)
    events: list[SessionEvent] = field(default_factory=list)  # newest last
    replay: ReplayState | None = None  # where a replay is (None: a vehicle is flown)
    survey: SurveyStatus | None = None  # the live survey's, once one has flown
    camera: CameraStats | None = None  # the front camera's stream
    detections: Detections | None = None  # the newest frame's people
    front_rgb: np.ndarray | None = None  # the newest front frame with its boxes drawn (once for every browser)
    fleet: tuple[FleetCard, ...] = ()  # a fleet's vehicles, in order; () for one vehicle
    vehicle: str = ""  # the vehicle the panes show ("" for a single vehicle)
    radio: str = ""  # a fleet's shared radio: planned and taken ("" for none)


V = TypeVar("V")
V_co = TypeVar("V_co", covariant=True)


class Control(Protocol):
    """A control the lease's holder alone may use."""

    disabled: bool


class _Valued(Protocol[V_co]):
    @property
    def value(self) -> V_co: ...


def set_value(handle: _Valued[V], value: V) -> None:
    """A control's value set from here (it calls the control's update callbacks with no client).
    (viser's `value` setter is hidden from mypy: viser defines a method between it and its getter.)"""
    handle.value = value  # type: ignore[misc]


H = TypeVar("H", bound=Control)


class Cockpit:
    """One browser's page: its viser client, its way into the API, its toasts, and which of its
    controls only the lease's holder may use."""

    def __init__(self, client: viser.ClientHandle, api: ApiClient) -> None:
        self.client, self.api, self.gui = client, api, client.gui
        self.toasts = Toasts(client)
        self.controls: list[Control] = []
        self.mine = False  # this browser holds the lease (set before each draw)

    def control(self, handle: H) -> H:
        """`handle`, enabled only while this browser holds the lease."""
        self.controls.append(handle)
        return handle

    def attempt(self, action: Callable[[], object]) -> None:
        """Carry out a control's action; a refusal is shown, never swallowed."""
        try:
            action()
        except Refused as exc:
            self.refused("Refused", exc.reason)

    def refused(self, title: str, reason: str) -> None:
        self.toasts.say("refused", title, reason, colour="red")

    def button(self, label: str, action: Callable[[], object], hint: str | None = None) -> viser.GuiButtonHandle:
        """A pilot's button carrying out `action`."""
        b = self.control(self.gui.add_button(label, hint=hint))
        b.on_click(lambda _: self.attempt(action))
        return b


class Pane(Protocol):
    """A pane: built (its constructor) under the tab it lives in, drawn at the panes' rate."""

    def draw(self, now: Now) -> None: ...


class Listed(Pane, Protocol):
    """A pane that also shows what is read from the API rather than the bus (every few seconds,
    on a thread of its own: a slow call never holds up the panes)."""

    def refresh(self) -> None: ...
