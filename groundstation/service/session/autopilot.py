"""What the session does by itself, from the bus (the control loop's and the link's threads): the
mission flown leg by leg, the failsafes, a rotor fault's recovery, a link lost and back, the
touchdown, and the mission's status twice a second."""

from __future__ import annotations

import math
import time
from dataclasses import replace

from groundstation.core.flight.command import Command
from groundstation.core.flight.controller import Mode
from groundstation.core.state_table import AIRBORNE, ON_THE_GROUND
from groundstation.core.tracking.follow import STEER_WITHIN_S
from groundstation.service.session.commands import Commands
from groundstation.service.session.failsafe import failsafe
from groundstation.service.session.machine import Machine
from protocols.messages import (
    Battery,
    Detections,
    FaultStatus,
    FlightState,
    LinkEvent,
    MissionStatus,
    MotorCommandSent,
)
from protocols.states import BatteryState, EventKind, MissionState, SessionState
from protocols.status import FaultRecord

S = SessionState
REST_SEP_M = 0.06  # a separation below this, on the ground, is at rest
LANDED_TICKS = 50  # this long (0.5 s) on the floor with the motors off is a touchdown
LANDED_SEP_M = 0.08
RETURN_REACH_M = 0.25
RECOVERY_REACH_M = 0.5  # fault recovery on three motors: the campaign's "recovered" radius
SETTLE_TICKS = 50  # after a short link loss, this long (0.5 s) holding again before the mission resumes
MISSION_STATUS_HZ = 2.0


class Autopilot:
    """`session.autopilot`: subscribes to the battery, the motor commands, the estimate, the fault
    monitor and the link, and acts through the session's commands."""

    def __init__(self, machine: Machine, commands: Commands) -> None:
        self.s, self.commands = machine, commands
        self._pwm_zero = True
        self._before_loss: SessionState | None = None
        self._lost_at = 0.0  # (monotonic s) when the link was last lost
        self._recovery_reached = False
        bus = machine.bus
        bus.on(Battery, self._on_battery)
        bus.on(MotorCommandSent, self._on_motor)
        bus.on(FlightState, self._on_state)
        bus.on(FlightState, lambda fs: self.publish_mission_status(fs.t_ns), interval_s=1.0 / MISSION_STATUS_HZ)
        bus.on(FaultStatus, self._on_fault)
        bus.on(LinkEvent, self._on_link)
        bus.on(Detections, self._on_detections)

    def _on_battery(self, b: Battery) -> None:
        self.s.battery = b

    def _on_motor(self, m: MotorCommandSent) -> None:
        self._pwm_zero = not any(m.pwm)

    def _on_fault(self, f: FaultStatus) -> None:
        s = self.s
        if not f.detected or f.motor is None:
            return
        with s.lock:
            if s.state not in AIRBORNE - {S.FAULT_RECOVERY} or (s.faults and s.faults[-1].t_s == f.t_detect_s):
                return
            s.faults.append(FaultRecord(f.motor, f.t_detect_s, round(f.confidence, 3), f.detector))
            if s.executor is not None:
                s.executor.pause()
            self._recovery_reached = False
            s.note(f"rotor fault: motor {f.motor} (confidence {f.confidence:.2f})", "auto", EventKind.FAULT, f.motor)
            how = "spinning on the three motors left" if s.recover_spin else "on the three motors left, heading held"
            s.go(S.FAULT_RECOVERY, f"motor {f.motor} failed: {how}, to the recovery point", "auto")

    def _on_link(self, ev: LinkEvent) -> None:
        s = self.s
        if s.closed:
            return
        with s.lock:
            if not ev.connected and s.state not in (S.DISCONNECTED, S.CONNECTING):
                self._before_loss, self._lost_at = s.state, time.monotonic()
                if s.executor is not None:
                    s.executor.pause()
                s.go(S.DISCONNECTED, f"link lost ({ev.reason}); the vehicle's watchdog stops its motors", "auto")
            elif ev.connected and s.state == S.DISCONNECTED and self._before_loss is not None:
                prev, self._before_loss = self._before_loss, None
                self._link_back(prev)

    def _link_back(self, prev: SessionState) -> None:
        """The link is back after a loss in state `prev`: hold where it is, go on recovering, or (on the
        ground) disarm."""
        s = self.s
        s.rest_ticks = 0
        lost_s = time.monotonic() - self._lost_at
        if prev == S.MISSION and lost_s < s.cfg.resume_after_loss_s:
            s.hold(restart=True)
            s.go(S.HOLDING, f"link back after {lost_s:.1f} s: holding, then resuming the mission", "auto")
            s.resume_in = SETTLE_TICKS
        elif prev in (S.HOLDING, S.MISSION, S.TRACKING, S.RETURNING, S.LANDING):
            s.hold(restart=True)
            longer = f" after {lost_s:.1f} s" if prev == S.MISSION else ""
            s.go(S.HOLDING, f"link back{longer}: holding where it is (resume to continue the mission)", "auto")
        elif prev == S.FAULT_RECOVERY:
            s.go(S.FAULT_RECOVERY, "link back: continuing the fault recovery", "auto")
        elif prev == S.EMERGENCY_STOPPED:
            s.go(S.EMERGENCY_STOPPED, "link back", "auto")
        else:
            s.quietly(s.link.disarm)
            s.idle()
            s.go(S.DISARMED, "link back", "auto")

    def _on_state(self, fs: FlightState) -> None:
        s = self.s
        with s.lock:
            s.pos, s.yaw, s.sep = (fs.x, fs.y, fs.z), fs.yaw, fs.sep
            s.state_ticks += 1
            st = s.state
            if st in ON_THE_GROUND and fs.sep < REST_SEP_M:
                s.rest_ticks += 1
            elif st not in ON_THE_GROUND - {S.EMERGENCY_STOPPED}:
                s.rest_ticks = 0
            if st == S.MISSION:
                self._mission_tick(fs)
            elif st == S.HOLDING and self.s.resume_in is not None:
                self._settle()
            elif st == S.TRACKING:
                self._target_lost()
            elif st == S.RETURNING and math.dist(s.pos, s.recovery) < RETURN_REACH_M:
                self.commands.descend("at the recovery point: landing", "auto")
            near = math.dist(s.pos[:2], s.recovery[:2]) < RECOVERY_REACH_M
            if st == S.FAULT_RECOVERY and not self._recovery_reached and near:
                self._recovery_reached = True
                s.note("recovery point reached", "auto", EventKind.FAULT)
            if s.state in (S.LANDING, S.FAULT_RECOVERY):
                s.still_ticks = s.still_ticks + 1 if (fs.sep < LANDED_SEP_M and self._pwm_zero) else 0
                if s.still_ticks >= LANDED_TICKS:
                    self._landed()
            self._failsafes()

    def _on_detections(self, d: Detections) -> None:
        """Tracking: the setpoint that centres the target, from this frame's track of it (or, for a
        few seconds without one, towards where the person is going)."""
        s = self.s
        with s.lock:
            run = s.tracking
            if s.state != S.TRACKING or run is None:
                return
            i = d.track_id.index(d.target_id) if d.target_id in d.track_id else None
            fresh = i is not None and d.track_unseen_s[i] <= STEER_WITHIN_S
            box = (d.track_x0[i], d.track_y0[i], d.track_x1[i], d.track_y1[i]) if i is not None and fresh else None
            go = run.pursuit.aim(d.frame_t_ns / 1e9, (*s.pos, s.yaw), box, (d.width, d.height),
                                 i is not None and d.track_unseen_s[i] == 0)
            if fresh and go is not None:
                if run.target_id != d.target_id:
                    s.note(f"tracking person {d.target_id}, about {go.distance_m:.1f} m away", "auto",
                           EventKind.TRACKING)
                run.target_id, run.last_seen_s = d.target_id, time.monotonic()
            if go is not None:
                s.command(Command(Mode.GOTO, go.target, yaw_rad=go.yaw_rad, speed_mps=run.request.settings.speed_mps,
                                  recovery=s.recovery))

    def _target_lost(self) -> None:
        run = self.s.tracking
        if run is not None and time.monotonic() - run.last_seen_s > run.request.lost_after_s:
            self.s.note(f"target lost: not seen for {run.request.lost_after_s:g} s", "auto", EventKind.TARGET)
            self.commands.stop_tracking("target lost: holding", "auto")

    def _settle(self) -> None:
        """A tick of holding after a short link loss: the mission resumes once it has held long enough."""
        assert self.s.resume_in is not None
        self.s.resume_in -= 1
        if self.s.resume_in <= 0:
            self.s.resume_in = None
            self.commands.resume(by="auto")

    def _mission_tick(self, fs: FlightState) -> None:
        s = self.s
        ex = s.executor
        assert ex is not None
        cmd, event = ex.tick(fs.t_ns / 1e9, s.pos, s.sep)
        if event:
            s.note(event, "auto", EventKind.WAYPOINT)
            self.publish_mission_status(fs.t_ns)
        if cmd is not None:
            s.command(replace(cmd, recovery=s.recovery))
        if ex.done:
            then = ex.mission.on_complete
            if then == "land":
                self.commands.descend("mission complete: landing", "auto")
            elif then == "return":
                self.commands.go_home("mission complete: returning", "auto")
            else:
                s.hold()
                s.go(S.HOLDING, "mission complete: holding", "auto")

    def _failsafes(self) -> None:
        s = self.s
        due = failsafe(s.state, s.pos, s.battery, s.fence)
        if due is None:
            return
        s.note(due.event, "auto", due.kind)
        if due.action == "land":
            self.commands.descend(due.reason, "auto")
        else:
            self.commands.go_home(due.reason, "auto")

    def _landed(self) -> None:
        s = self.s
        s.quietly(s.link.disarm)
        s.idle()
        s.flight.landed_t = time.monotonic()
        s.go(S.LANDED, "touched down: disarmed", "auto")
        self.publish_mission_status(time.monotonic_ns())

    def publish_mission_status(self, t_ns: int) -> None:
        s = self.s
        with s.lock:
            ex = s.executor
            if ex is None:
                s.bus.publish(MissionStatus(t_ns=t_ns, mission_id=None, leg=0, of_legs=0, state=MissionState.IDLE,
                                            distance_m=None, eta_s=None, energy_ok=True, reached=()))
                return
            p, left = s.flight.predicted, None
            if p is not None and s.flight.takeoff_t is not None:
                left = max(0.0, p.flight_time_s - (time.monotonic() - s.flight.takeoff_t))
            s.bus.publish(MissionStatus(t_ns=t_ns, mission_id=ex.mission_id, leg=ex.leg,
                                        of_legs=len(ex.waypoints), state=ex.phase,
                                        distance_m=ex.distance_m(s.pos),
                                        eta_s=None if left is None else round(left, 1),
                                        energy_ok=s.battery.state == BatteryState.OK,
                                        reached=tuple(ex.reached[i] for i in sorted(ex.reached)),
                                        predicted_energy_mAh=None if p is None else p.energy_mAh,
                                        predicted_flight_time_s=None if p is None else p.flight_time_s))
