"""The session's commands: what the pilot (or the API on the pilot's behalf) may ask, each refused
with a reason unless the state allows it (the table, `protocols.commands`), and the automatic
returns and landings the autopilot and the failsafes order. Every one ends in a transition or a
noted event."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Literal

from groundstation.core.flight.command import Command
from groundstation.core.flight.controller import Mode
from groundstation.core.mission.energy import EnergyEstimate, estimate_mission
from groundstation.core.mission.executor import MissionExecutor
from groundstation.core.mission.model import RETURN_SPEED_MPS, Mission
from groundstation.core.mission.survey import taller_roof
from groundstation.core.state_table import AIRBORNE, CommandRefused, allowed, require
from groundstation.core.tracking.follow import FollowSettings, TrackingRun, TrackStart
from groundstation.service.session.machine import DEFAULT_FENCE, Machine
from protocols.commands import COMMANDS
from protocols.messages import TrackRequest
from protocols.states import BatteryState, EventKind, SessionState
from protocols.telemetry import TOF_MAX_M, TOF_MIN_M

S = SessionState
CALIBRATION_TICKS = 100  # 1 s at rest on the floor before take-off: the estimator learns the biases


class Commands:
    """`session.commands`: arming, take-off, missions, return, landing, the emergency stop, and
    what a lost pilot leads to."""

    def __init__(self, machine: Machine) -> None:
        self.s = machine

    def allowed(self) -> tuple[str, ...]:
        """What the state table allows now, less resume and skip without a mission to do them to."""
        ex = self.s.executor
        no_mission = ("resume", "skip") if ex is None or ex.done else ()
        return tuple(c for c in allowed(self.s.state) if c not in no_mission)

    def command(self, /, name: str, by: str = "pilot", **args: object) -> object:
        """The table's command `name` with its arguments (its body model's fields), as the API and
        the flight process's proxy give it; what its handler returns."""
        if name not in COMMANDS:
            raise CommandRefused(f"no command named {name!r}", 404)
        handler: Callable[..., object] = getattr(self, name)
        return handler(by=by, **args)

    def arm(self, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "arm")
            if s.battery.state == BatteryState.CRITICAL:
                raise CommandRefused(f"battery critical ({s.battery.charge_pct:.0f}%): charge it before arming")
            failed = next((f for f in s.faults if not f.cleared), None)
            if failed is not None:
                raise CommandRefused(
                    f"motor {failed.motor} failed in flight: check it, then clear_faults before arming"
                )
            s.link.arm()
            s.idle(recovery=s.recovery)
            s.go(S.ARMED, "armed", by)

    def disarm(self, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "disarm")
            s.link.disarm()
            s.idle()
            if s.state != S.DISARMED:
                s.go(S.DISARMED, "disarmed", by)

    def clear_faults(self, by: str = "pilot") -> None:
        """On the ground, after the failed motor was checked: the fault monitor starts afresh."""
        s = self.s
        with s.lock:
            require(s.state, "clear_faults")
            assert s.loop is not None
            s.loop.reset_faults()
            s.faults = [replace(f, cleared=True) for f in s.faults]
            s.note("rotor faults cleared", by, EventKind.FAULT)

    def _check_calibrated(self) -> None:
        ticks = self.s.rest_ticks
        if ticks < CALIBRATION_TICKS:
            raise CommandRefused(
                f"still calibrating on the floor ({ticks / 100:.1f} of {CALIBRATION_TICKS / 100:.1f} s); "
                "try again in a moment"
            )

    def takeoff(self, height_m: float, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "takeoff")
            if not (math.isfinite(height_m) and TOF_MIN_M <= height_m <= TOF_MAX_M):
                raise CommandRefused(f"height_m must be within {TOF_MIN_M}..{TOF_MAX_M} m, got {height_m}", 422)
            self._check_calibrated()
            x, y, _ = s.pos
            s.fence, s.recovery = DEFAULT_FENCE, (x, y, min(1.0, height_m))
            s.recover_spin = True
            s.hold((x, y, height_m))
            s.start_flight()
            s.go(S.HOLDING, f"take-off to {height_m:.2f} m", by)

    def check_mission(self, mission: Mission) -> EnergyEstimate:
        """The pre-flight energy check of `mission` flown from here, against the battery as it is now."""
        s = self.s
        z = s.pos[2] if s.state in AIRBORNE else 0.0
        return estimate_mission(mission, s.battery.charge_pct, start=(s.pos[0], s.pos[1], z), profile=s.cfg.profile,
                                roofs=s.roofs)

    def start_mission(
        self, mission: Mission, mission_id: str | None = None, override_energy: bool = False, by: str = "pilot"
    ) -> EnergyEstimate:
        s = self.s
        with s.lock:
            require(s.state, "start_mission")
            if s.state == S.ARMED:
                self._check_calibrated()
            if not mission.geofence.contains(s.pos, margin=0.05):
                raise CommandRefused(
                    f"the vehicle at {tuple(round(v, 2) for v in s.pos)} is outside the mission's geofence"
                )
            for k, survey in enumerate(mission.surveys):
                problem = taller_roof(survey, [(r.name, r.corners, r.height_m) for r in s.roofs])
                if problem is not None:
                    raise CommandRefused(f"surveys.{k}: {problem}")
            if s.battery.t_ns == 0:  # (an energy check against no reading would say it holds nothing)
                raise CommandRefused("the battery has not been read yet: start again in a moment")
            check = self.check_mission(mission)
            if not check.feasible and not override_energy:
                raise CommandRefused(f"not enough energy: {check.message}; start with override_energy to fly anyway")
            s.fence, s.recovery = mission.geofence, mission.recovery
            s.recover_spin = mission.fault_recovery == "spin"
            s.executor = MissionExecutor(mission, mission_id, s.pos)
            if s.state == S.ARMED:
                s.start_flight()
            s.flight.predicted = check
            s.hold()
            name = mission_id or mission.name
            surveys = f", {len(mission.surveys)} survey(s)" if mission.surveys else ""
            s.go(S.MISSION, f"mission {name + ' ' if name else ''}started ({len(s.executor.waypoints)} waypoints"
                 f"{surveys})", by)
            return check

    def pause(self, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "pause")
            assert s.executor is not None
            s.executor.pause()
            s.hold()
            s.go(S.HOLDING, "mission paused", by)

    def resume(self, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "resume")
            if s.executor is None or s.executor.done:
                raise CommandRefused("there is no paused mission to resume")
            s.executor.resume()
            s.go(S.MISSION, f"mission resumed at waypoint {s.executor.leg + 1}", by)

    def skip(self, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "skip")
            if s.executor is None or s.executor.done:
                raise CommandRefused("there is no mission to skip a waypoint of")
            s.executor.skip()
            s.note(f"skipped to waypoint {s.executor.leg + 1}", by, EventKind.WAYPOINT)

    def track(self, *, target: Literal["largest", "at"], u_px: float, v_px: float, lost_after_s: float,
              distance_m: float, by: str = "pilot") -> None:
        """Follow a person the front camera sees: the largest in view, or the one under a pixel
        (`protocols.commands.TrackIn`'s fields)."""
        request = TrackStart(target, u_px, v_px, lost_after_s, FollowSettings(distance_m=distance_m))
        s = self.s
        with s.lock:
            require(s.state, "track")
            if s.camera_uri is None:
                raise CommandRefused("no front camera to track with: the emulated deck (serve --sim-camera on) "
                                     "or a real one (serve --camera tcp://HOST:5000)")
            if s.executor is not None:
                s.executor.pause()
            s.tracking = TrackingRun(request, last_seen_s=time.monotonic())
            s.bus.publish(TrackRequest(t_ns=time.monotonic_ns(), choose=request.choose, u_px=request.u_px,
                                       v_px=request.v_px))
            if s.state != S.TRACKING:
                s.hold()
            whom = "the largest person in view" if request.choose == "largest" else (
                f"the person at ({request.u_px:.0f}, {request.v_px:.0f}) px")
            s.go(S.TRACKING, f"tracking {whom}", by)

    def track_stop(self, by: str = "pilot") -> None:
        with self.s.lock:
            require(self.s.state, "track_stop")
            self.stop_tracking("tracking stopped: holding", by)

    def stop_tracking(self, reason: str, by: str) -> None:
        """Holding where it is (the machine lets the target go): the pilot's stop, a target lost too long."""
        self.s.hold()
        self.s.go(S.HOLDING, reason, by)

    def return_home(self, by: str = "pilot") -> None:
        with self.s.lock:
            require(self.s.state, "return_home")
            self.go_home("return to the recovery point", by)

    def go_home(self, reason: str, by: str) -> None:
        """To the recovery point, the mission (if any) paused: the pilot's return and the automatic ones."""
        s = self.s
        if s.executor is not None:
            s.executor.pause()
        s.command(Command(Mode.GOTO, s.recovery, yaw_rad=s.yaw, speed_mps=RETURN_SPEED_MPS, recovery=s.recovery))
        s.go(S.RETURNING, reason, by)

    def land(self, by: str = "pilot") -> None:
        with self.s.lock:
            require(self.s.state, "land")
            self.descend(reason="landing", by=by)

    def descend(self, reason: str, by: str) -> None:
        """Down where it is, the mission (if any) paused: the pilot's landing and the automatic ones."""
        s = self.s
        if s.executor is not None:
            s.executor.pause()
        s.command(Command(Mode.DESCEND, s.pos, yaw_rad=s.yaw, speed_mps=0.3, recovery=s.recovery))
        s.still_ticks = 0
        s.go(S.LANDING, reason, by)

    def emergency_stop(self, by: str = "pilot") -> None:
        s = self.s
        with s.lock:
            require(s.state, "emergency_stop")
            s.link.emergency_stop()
            s.idle()
            if s.executor is not None:
                s.executor.pause()
            s.go(S.EMERGENCY_STOPPED, "emergency stop: motors off, disarmed", by)

    def pilot_lost(self, pilot: str, why: str) -> None:
        """The pilot's page or client went away holding the lease: in the air, what `--pilot-lost`
        says (hold: a mission paused where it is; continue; return; land); an automatic return,
        landing or fault recovery goes on as it was. On the ground, only said."""
        s = self.s
        with s.lock:
            action, st = s.cfg.pilot_lost, s.state
            said = f"pilot {pilot} lost ({why})"
            if st not in AIRBORNE or action == "continue" or st == S.FAULT_RECOVERY:
                goes = "the flight goes on" if st in AIRBORNE else "on the ground"
                s.note(f"{said}: {goes}", "auto", EventKind.PILOT)
            elif action == "hold" and st == S.MISSION:
                self.pause(by="auto")
                s.note(f"{said}: holding, the mission paused", "auto", EventKind.PILOT)
            elif action == "hold" and st == S.TRACKING:
                self.stop_tracking(f"{said}: tracking stopped, holding", "auto")
            elif action == "return" and st in (S.HOLDING, S.MISSION, S.TRACKING):
                self.go_home(f"{said}: returning to the recovery point", "auto")
            elif action == "land" and st in (S.HOLDING, S.MISSION, S.TRACKING, S.RETURNING):
                self.descend(f"{said}: landing", "auto")
            else:
                s.note(f"{said}: {st.value} goes on", "auto", EventKind.PILOT)
