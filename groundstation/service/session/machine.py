"""The session's state machine and what it knows, shared by the session's parts: the state and
its transitions (each published as a SessionEvent), the vehicle as last estimated, the flight, the
mission being flown, and the commanding of the control loop. `Session` is this with a life cycle
and its parts; the parts take this, never the Session, so that none of them imports another's
owner."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from groundstation.adapters.link.emulator import Emulator
from groundstation.adapters.link.errors import LinkError
from groundstation.adapters.link.vehicle import VehicleLink
from groundstation.core.bus import Bus
from groundstation.core.config import SessionConfig
from groundstation.core.flight.command import Command
from groundstation.core.flight.controller import Mode
from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.mission.executor import MissionExecutor
from groundstation.core.mission.model import Geofence, Vec3
from groundstation.core.state_table import check_transition
from groundstation.core.tracking.follow import TrackingRun
from groundstation.service.session.control_loop import ControlLoop
from protocols.messages import Battery, SessionEvent, TrackRequest, severity_of
from protocols.states import BatteryState, EventKind, SessionState
from protocols.status import FaultRecord, RoofOutline
from protocols.telemetry import TOF_MAX_M
from protocols.world import load, outlines

S = SessionState
DEFAULT_FENCE = Geofence(min=(-5.0, -5.0, 0.0), max=(5.0, 5.0, TOF_MAX_M))  # a take-off's, without a mission
_UNKNOWN_BATTERY = Battery(t_ns=0, vbat_v=0.0, charge_pct=0.0, current_a=0.0, used_mAh=0.0, remaining_s=None,
                           state=BatteryState.OK)


@dataclass
class FlightTimes:
    """This flight's take-off and touchdown (monotonic s), the charge used by take-off, and the
    energy check it started with."""

    takeoff_t: float | None = None
    landed_t: float | None = None
    used_at_takeoff_mAh: float = 0.0
    predicted: EnergyEstimate | None = None


class Machine:
    def __init__(self, bus: Bus, cfg: SessionConfig, link: VehicleLink) -> None:
        self.bus = bus
        self.cfg = cfg
        self.link = link
        self.state = S.DISCONNECTED
        self.lock = threading.RLock()
        self.emulator: Emulator | None = None
        self.loop: ControlLoop | None = None
        self.executor: MissionExecutor | None = None
        self.fence = DEFAULT_FENCE
        # The world's roofs the station was given (`--world`; checked by the CLI), as a map shows them.
        self.roofs: tuple[RoofOutline, ...] = () if cfg.world is None else outlines(load(cfg.world))
        self.recovery: Vec3 = (*cfg.home_m, 1.0)
        self.recover_spin = True  # the mission's `fault_recovery`
        self.faults: list[FaultRecord] = []
        self.flight = FlightTimes()
        self.battery = _UNKNOWN_BATTERY
        # The vehicle as last estimated, and the counts of ticks the parts judge it by.
        self.pos: Vec3 = (*cfg.home_m, 0.0)
        self.yaw = 0.0
        self.sep = 0.0
        self.rest_ticks = 0  # consecutive ticks at rest on the floor
        self.state_ticks = 0  # every FlightState since the start
        self.still_ticks = 0  # consecutive ticks on the floor with the motors off, while landing
        self.resume_in: int | None = None  # ticks of holding left before a mission paused by a short loss resumes
        self.tracking: TrackingRun | None = None  # the person followed, while tracking
        self.camera_uri: str | None = None  # where the front camera's stream is read from, once it runs
        self._closed = threading.Event()

    # --- the state machine ---------------------------------------------------------------------
    def go(self, to: SessionState, reason: str, by: str) -> None:
        check_transition(self.state, to)
        frm, self.state = self.state, to
        if to != S.HOLDING:
            self.resume_in = None  # (a mission waiting to resume after a short loss: the pilot decided otherwise)
        if to != S.TRACKING and self.tracking is not None:  # (whatever ends tracking lets the target go)
            self.tracking = None
            self.bus.publish(TrackRequest(t_ns=time.monotonic_ns(), choose="stop"))
        self._event(frm, to, reason, by)

    def _event(self, frm: SessionState, to: SessionState, reason: str, by: str,
               kind: EventKind = EventKind.TRANSITION, motor: int | None = None) -> None:
        self.bus.publish(SessionEvent(t_ns=time.monotonic_ns(), from_state=frm, to_state=to, reason=reason,
                                      by=by, kind=kind, motor=motor, severity=severity_of(kind, to, reason)))

    def note(self, reason: str, by: str, kind: EventKind, motor: int | None = None) -> None:
        """An event that leaves the state as it is."""
        self._event(self.state, self.state, reason, by, kind, motor)

    def command(self, cmd: Command) -> None:
        assert self.loop is not None  # (every state that commands is a connected one)
        self.loop.command(replace(cmd, recover_spin=self.recover_spin))

    def hold(self, target: Vec3 | None = None, restart: bool = False) -> None:
        self.command(Command(Mode.HOLD, target or self.pos, yaw_rad=self.yaw, speed_mps=0.3, recovery=self.recovery,
                              restart=restart))

    def idle(self, recovery: Vec3 | None = None) -> None:
        self.command(Command(Mode.IDLE, recovery=recovery))

    @staticmethod
    def quietly(action: Callable[[], None]) -> None:
        """Run a link command whose failure changes nothing (the vehicle disarms itself anyway)."""
        try:
            action()
        except LinkError:
            pass

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    def start_flight(self) -> None:
        self.flight = FlightTimes(takeoff_t=time.monotonic(), used_at_takeoff_mAh=self.battery.used_mAh)
