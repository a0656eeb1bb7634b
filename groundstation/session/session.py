"""The flight session: one vehicle's life from connecting to landing, as the state machine of
states.py around the link and the control loop, with the mission executor and the failsafes.

Commands come from the API (or `fly`) and are refused with a reason when the state does not allow
them; automatic transitions come from the bus. Every transition is published as a SessionEvent.
The per-tick work runs in the control loop's thread, on the state it has just published.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from groundstation.bus import Bus
from groundstation.config import SessionConfig
from groundstation.flight.command import Command
from groundstation.flight.controller import Mode
from groundstation.link.emulator import Emulator, EmulatorError
from groundstation.link.errors import LinkError
from groundstation.link.params import ParamRefused
from groundstation.link.vehicle import VehicleLink
from groundstation.mission.energy import EnergyEstimate, estimate_mission
from groundstation.mission.executor import MissionExecutor
from groundstation.mission.model import RETURN_SPEED_MPS, Geofence, Mission, Vec3
from groundstation.session.battery import BatteryMeter
from groundstation.session.control_loop import ControlLoop
from groundstation.session.duty_cycle import DutyMeter
from groundstation.session.failsafe import failsafe
from groundstation.session.states import (
    AIRBORNE,
    ON_THE_GROUND,
    CommandRefused,
    SessionState,
    check_transition,
    require,
)
from protocols import emulator as sim
from protocols import status as report
from protocols.messages import (
    Battery,
    FaultStatus,
    FlightState,
    LinkEvent,
    MissionStatus,
    MotorCommandSent,
    SessionEvent,
)
from protocols.telemetry import TOF_MAX_M, TOF_MIN_M

S = SessionState
DEFAULT_FENCE = Geofence(min=(-5.0, -5.0, 0.0), max=(5.0, 5.0, TOF_MAX_M))
CALIBRATION_TICKS = 100  # 1 s at rest on the floor before take-off: the estimator learns the biases
REST_SEP_M = 0.06  # a separation below this, on the ground, is at rest
LANDED_TICKS = 50  # this long (0.5 s) on the floor with the motors off is a touchdown
LANDED_SEP_M = 0.08
RETURN_REACH_M = 0.25
RECOVERY_REACH_M = 0.5  # fault recovery on three motors: the campaign's "recovered" radius
SETTLE_TICKS = 50  # after a short link loss, this long (0.5 s) holding again before the mission resumes
FIRST_TICKS = 25  # a new connection's first estimates (0.25 s): its separation is the ToF's by then
MISSION_STATUS_HZ = 2.0
_PARAM_STATUS = {"unknown": 404, "read-only": 403, "value": 422}
_UNKNOWN_BATTERY = Battery(t_ns=0, vbat_v=0.0, charge_pct=0.0, current_a=0.0, used_mAh=0.0, remaining_s=None,
                           state="ok")


_INJECTION_KIND = {sim.MotorFault: "motor", sim.Gust: "gust", sim.Obstacle: "obstacle", sim.Cut: "link_cut"}


@dataclass
class _Flight:
    takeoff_t: float | None = None
    landed_t: float | None = None
    used_at_takeoff_mAh: float = 0.0
    predicted: EnergyEstimate | None = None


class Session:
    def __init__(self, bus: Bus, cfg: SessionConfig | None = None) -> None:
        self.bus = bus
        self.cfg = cfg or SessionConfig()
        self.state = S.DISCONNECTED
        self.emulator: Emulator | None = None
        self.link = VehicleLink(bus, tempfile.mkdtemp(prefix="beavis-toc-"), lost_after_s=self.cfg.link_timeout_s)
        self.loop: ControlLoop | None = None
        # They live on the bus: the session hears the battery as everyone does, on /vehicle/battery.
        self.meters = (BatteryMeter(bus, self.cfg.profile), DutyMeter(bus))
        self.executor: MissionExecutor | None = None
        self.fence = DEFAULT_FENCE
        self.recovery: Vec3 = (0.0, 0.0, 1.0)
        self.recover_spin = True  # the mission's `fault_recovery`
        self.faults: list[report.FaultRecord] = []
        self._terrain: list[tuple[sim.Obstacle, float]] = []  # injected obstacles and when (monotonic s) they go
        self.flight = _Flight()
        self.battery = _UNKNOWN_BATTERY
        self._lock = threading.RLock()
        self._pos: Vec3 = (0.0, 0.0, 0.0)
        self._yaw = 0.0
        self._sep = 0.0
        self._rest_ticks = 0  # consecutive ticks at rest on the floor
        self._state_ticks = 0  # every FlightState since the start
        self._still_ticks = 0  # consecutive ticks on the floor with the motors off, while landing
        self._pwm_zero = True
        self._before_loss: SessionState | None = None
        self._lost_at = 0.0  # (monotonic s) when the link was last lost
        self._resume_in: int | None = None  # ticks of holding left before a mission paused by a short loss resumes
        self._recovery_reached = False
        self._closed = threading.Event()
        self._retry: threading.Thread | None = None
        self._run_dir: Path | None = None
        bus.on(Battery, self._on_battery)
        bus.on(MotorCommandSent, self._on_motor)
        bus.on(FlightState, self._on_state)
        bus.on(FlightState, lambda fs: self._publish_mission_status(fs.t_ns), interval_s=1.0 / MISSION_STATUS_HZ)
        bus.on(FaultStatus, self._on_fault)
        bus.on(LinkEvent, self._on_link)

    # --- life cycle ----------------------------------------------------------------------------
    def start(self, timeout_s: float = 20.0, retry_s: float | None = None) -> None:
        """Connect (starting the emulator for link "sim"). Unreachable: CommandRefused, or with
        `retry_s` the session stays disconnected and keeps trying every retry_s in the background
        (a vehicle switched on after the station, a radio plugged in late)."""
        try:
            if self.cfg.link == "sim":
                cfg = self.cfg
                self.emulator = Emulator(self.run_dir, seed=cfg.seed, battery_pct=cfg.sim_battery_pct,
                                         thermal=cfg.sim_thermal)
            self._connect(timeout_s)
        except (LinkError, EmulatorError) as exc:
            if retry_s is None or self.emulator is not None:
                raise CommandRefused(str(exc), 503) from None
            self._retry = threading.Thread(
                target=self._keep_trying, args=(retry_s, timeout_s), name="session-connect", daemon=True
            )
            self._retry.start()

    def _connect(self, timeout_s: float) -> None:
        uri = self.emulator.uri if self.emulator is not None else self.cfg.link
        with self._lock:
            self._go(S.CONNECTING, f"connecting to {uri}", "auto")
        try:
            self.link.open(uri, timeout_s=timeout_s)
        except LinkError as exc:
            with self._lock:
                self._go(S.DISCONNECTED, str(exc), "auto")
            raise
        self.loop = ControlLoop(self.bus, self.link, detector=self.cfg.detector)
        self._found(uri)

    def _found(self, uri: str) -> None:
        """Connected: the vehicle as it is. One still armed and in the air (this station's flight
        process restarted, or a new station took over) is held where it is, never re-armed; one
        armed on the floor is disarmed."""
        armed = self.link.wait_armed_state(timeout_s=1.0)
        deadline = time.monotonic() + 1.0
        while armed and self._state_ticks < FIRST_TICKS and time.monotonic() < deadline:
            time.sleep(0.02)  # (the estimate's first ticks: the separation the ToF gives)
        with self._lock:
            if armed and self._sep >= REST_SEP_M:
                self._hold(restart=True)
                self._start_flight()
                self._go(S.HOLDING, f"found the vehicle in the air at {uri} ({self._sep:.2f} m up, armed): "
                                    "holding where it is", "auto")
                return
            if armed:
                self._quietly(self.link.disarm)
            self._go(S.DISARMED, f"connected to {uri}" + (" (armed on the floor: disarmed)" if armed else ""), "auto")

    def _keep_trying(self, retry_s: float, timeout_s: float) -> None:
        while not self._closed.wait(retry_s):
            try:
                self._connect(timeout_s)
                return
            except LinkError:
                continue

    @property
    def run_dir(self) -> Path:
        """Where the emulated vehicle says where it is: the station's, or a private one of ours."""
        if self._run_dir is None:
            self._run_dir = Path(self.cfg.run_dir or tempfile.mkdtemp(prefix="beavis-run-"))
        return self._run_dir

    def close(self, leave_flying: bool = False) -> None:
        """Stop: the vehicle disarmed and the emulated one powered off; with `leave_flying` (this
        process hands the vehicle on) only the link closes: the vehicle's watchdog stops the motors
        and it floats, armed, until the next station takes it."""
        self._closed.set()
        if self._retry is not None:
            self._retry.join(timeout=30.0)
        if self.loop is not None:
            self.loop.stop()
        if self.link.connected and not leave_flying:
            self._quietly(self.link.disarm)
        self.link.close()
        if self.emulator is not None:
            self.emulator.detach() if leave_flying else self.emulator.stop()
        if self._run_dir is not None and self.cfg.run_dir is None and not leave_flying:
            shutil.rmtree(self._run_dir, ignore_errors=True)  # (our private one)

    # --- the state machine ---------------------------------------------------------------------
    def _go(self, to: SessionState, reason: str, by: str) -> None:
        check_transition(self.state, to)
        frm, self.state = self.state, to
        if to != S.HOLDING:
            self._resume_in = None  # (a mission waiting to resume after a short loss: the pilot decided otherwise)
        self._event(frm, to, reason, by)

    def _event(self, frm: SessionState, to: SessionState, reason: str, by: str, kind: str = "transition",
               motor: int | None = None) -> None:
        self.bus.publish(SessionEvent(t_ns=time.monotonic_ns(), from_state=frm.value, to_state=to.value, reason=reason,
                                      by=by, kind=kind, motor=motor))

    def _note(self, reason: str, by: str, kind: str, motor: int | None = None) -> None:
        """An event that leaves the state as it is."""
        self._event(self.state, self.state, reason, by, kind, motor)

    def _command(self, cmd: Command) -> None:
        assert self.loop is not None  # (every state that commands is a connected one)
        self.loop.command(replace(cmd, recover_spin=self.recover_spin))

    def _hold(self, target: Vec3 | None = None, restart: bool = False) -> None:
        self._command(Command(Mode.HOLD, target or self._pos, yaw_rad=self._yaw, speed_mps=0.3, recovery=self.recovery,
                              restart=restart))

    def _idle(self, recovery: Vec3 | None = None) -> None:
        self._command(Command(Mode.IDLE, recovery=recovery))

    @staticmethod
    def _quietly(action: Callable[[], None]) -> None:
        """Run a link command whose failure changes nothing (the vehicle disarms itself anyway)."""
        try:
            action()
        except LinkError:
            pass

    # --- commands ------------------------------------------------------------------------------
    def arm(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED}, "arm")
            if self.battery.state == "critical":
                raise CommandRefused(f"battery critical ({self.battery.charge_pct:.0f}%): charge it before arming")
            failed = next((f for f in self.faults if not f.cleared), None)
            if failed is not None:
                raise CommandRefused(
                    f"motor {failed.motor} failed in flight: check it, then clear_faults before arming"
                )
            self.link.arm()
            self._idle(recovery=self.recovery)
            self._go(S.ARMED, "armed", by)

    def disarm(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.ARMED, S.LANDED, S.EMERGENCY_STOPPED, S.DISARMED}, "disarm")
            self.link.disarm()
            self._idle()
            if self.state != S.DISARMED:
                self._go(S.DISARMED, "disarmed", by)

    def clear_faults(self, by: str = "pilot") -> None:
        """On the ground, after the failed motor was checked: the fault monitor starts afresh."""
        with self._lock:
            require(self.state, {S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED}, "clearing faults")
            assert self.loop is not None
            self.loop.reset_faults()
            self.faults = [replace(f, cleared=True) for f in self.faults]
            self._note("rotor faults cleared", by, "fault")

    def _check_calibrated(self) -> None:
        if self._rest_ticks < CALIBRATION_TICKS:
            raise CommandRefused(
                f"still calibrating on the floor ({self._rest_ticks / 100:.1f} of {CALIBRATION_TICKS / 100:.1f} s); "
                "try again in a moment"
            )

    def _start_flight(self) -> None:
        self.flight = _Flight(takeoff_t=time.monotonic(), used_at_takeoff_mAh=self.battery.used_mAh)

    def takeoff(self, height_m: float, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.ARMED}, "take-off")
            if not (math.isfinite(height_m) and TOF_MIN_M <= height_m <= TOF_MAX_M):
                raise CommandRefused(f"height_m must be within {TOF_MIN_M}..{TOF_MAX_M} m, got {height_m}", 422)
            self._check_calibrated()
            x, y, _ = self._pos
            self.fence, self.recovery = DEFAULT_FENCE, (x, y, min(1.0, height_m))
            self.recover_spin = True
            self._hold((x, y, height_m))
            self._start_flight()
            self._go(S.HOLDING, f"take-off to {height_m:.2f} m", by)

    def check_mission(self, mission: Mission) -> EnergyEstimate:
        """The pre-flight energy check of `mission` flown from here, against the battery as it is now."""
        z = self._pos[2] if self.state in AIRBORNE else 0.0
        return estimate_mission(
            mission, self.battery.charge_pct, start=(self._pos[0], self._pos[1], z), profile=self.cfg.profile
        )

    def start_mission(
        self, mission: Mission, mission_id: str | None = None, override_energy: bool = False, by: str = "pilot"
    ) -> EnergyEstimate:
        with self._lock:
            require(self.state, {S.ARMED, S.HOLDING}, "starting a mission")
            if self.state == S.ARMED:
                self._check_calibrated()
            if not mission.geofence.contains(self._pos, margin=0.05):
                raise CommandRefused(
                    f"the vehicle at {tuple(round(v, 2) for v in self._pos)} is outside the mission's geofence"
                )
            check = self.check_mission(mission)
            if not check.feasible and not override_energy:
                raise CommandRefused(f"not enough energy: {check.message}; start with override_energy to fly anyway")
            self.fence, self.recovery = mission.geofence, mission.recovery
            self.recover_spin = mission.fault_recovery == "spin"
            self.executor = MissionExecutor(mission, mission_id, self._pos)
            if self.state == S.ARMED:
                self._start_flight()
            self.flight.predicted = check
            self._hold()
            name = mission_id or mission.name
            self._go(S.MISSION, f"mission {name + ' ' if name else ''}started ({len(mission.waypoints)} waypoints)", by)
            return check

    def pause(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.MISSION}, "pause")
            assert self.executor is not None
            self.executor.pause()
            self._hold()
            self._go(S.HOLDING, "mission paused", by)

    def resume(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.HOLDING}, "resume")
            if self.executor is None or self.executor.done:
                raise CommandRefused("there is no paused mission to resume")
            self.executor.resume()
            self._go(S.MISSION, f"mission resumed at waypoint {self.executor.leg + 1}", by)

    def skip(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.MISSION, S.HOLDING}, "skip")
            if self.executor is None or self.executor.done:
                raise CommandRefused("there is no mission to skip a waypoint of")
            self.executor.skip()
            self._note(f"skipped to waypoint {self.executor.leg + 1}", by, "waypoint")

    def return_home(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.HOLDING, S.MISSION, S.LANDING}, "return")
            self._return("return to the recovery point", by)

    def _return(self, reason: str, by: str) -> None:
        if self.executor is not None:
            self.executor.pause()
        self._command(
            Command(Mode.GOTO, self.recovery, yaw_rad=self._yaw, speed_mps=RETURN_SPEED_MPS, recovery=self.recovery)
        )
        self._go(S.RETURNING, reason, by)

    def land(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, {S.HOLDING, S.MISSION, S.RETURNING}, "land")
            self._land("landing", by)

    def _land(self, reason: str, by: str) -> None:
        if self.executor is not None:
            self.executor.pause()
        self._command(Command(Mode.DESCEND, self._pos, yaw_rad=self._yaw, speed_mps=0.3, recovery=self.recovery))
        self._still_ticks = 0
        self._go(S.LANDING, reason, by)

    def emergency_stop(self, by: str = "pilot") -> None:
        with self._lock:
            require(self.state, set(S) - {S.DISCONNECTED, S.CONNECTING, S.EMERGENCY_STOPPED}, "emergency stop")
            self.link.emergency_stop()
            self._idle()
            if self.executor is not None:
                self.executor.pause()
            self._go(S.EMERGENCY_STOPPED, "emergency stop: motors off, disarmed", by)

    def pilot_lost(self, pilot: str, why: str) -> None:
        """The pilot's page or client went away holding the lease: in the air, what `--pilot-lost`
        says (hold: a mission paused where it is; continue; return; land); an automatic return,
        landing or fault recovery goes on as it was. On the ground, only said."""
        with self._lock:
            action, st = self.cfg.pilot_lost, self.state
            said = f"pilot {pilot} lost ({why})"
            if st not in AIRBORNE or action == "continue" or st == S.FAULT_RECOVERY:
                self._note(f"{said}: {'the flight goes on' if st in AIRBORNE else 'on the ground'}", "auto", "pilot")
            elif action == "hold" and st == S.MISSION:
                self.pause(by="auto")
                self._note(f"{said}: holding, the mission paused", "auto", "pilot")
            elif action == "return" and st in (S.HOLDING, S.MISSION):
                self._return(f"{said}: returning to the recovery point", "auto")
            elif action == "land" and st in (S.HOLDING, S.MISSION, S.RETURNING):
                self._land(f"{said}: landing", "auto")
            else:
                self._note(f"{said}: {st.value} goes on", "auto", "pilot")

    # --- the vehicle's params and the emulated world --------------------------------------------
    def params(self) -> dict[str, report.ParamInfo]:
        try:
            return self.link.params()
        except LinkError as exc:
            raise CommandRefused(str(exc), 503) from None

    def set_param(self, name: str, value: float) -> float:
        try:
            return self.link.set_param(name, value)
        except ParamRefused as exc:
            raise CommandRefused(str(exc), _PARAM_STATUS[exc.why]) from None
        except LinkError as exc:
            raise CommandRefused(str(exc), 503) from None

    def _emulated(self) -> Emulator:
        if self.emulator is None:
            raise CommandRefused("fault injection works on the emulated vehicle only (serve --link sim)")
        return self.emulator

    def inject(self, what: sim.Injection) -> None:
        """Emulated vehicle only: a motor fault (over the radio), a gust, an obstacle, a link cut."""
        emu = self._emulated()
        try:
            if isinstance(what, sim.MotorFault):
                self.link.inject_fault(what.motor, what.health)
            else:
                emu.send(what)
        except (LinkError, EmulatorError) as exc:
            raise CommandRefused(str(exc), 503) from None
        if isinstance(what, sim.Obstacle):
            with self._lock:
                self._terrain.append((what, time.monotonic() + what.duration_s))
        self._note(f"injected {_INJECTION_KIND[type(what)]} {vars(what)}", "pilot", "fault")

    def truth(self) -> sim.SimTruth:
        try:
            return self._emulated().truth()
        except EmulatorError as exc:
            raise CommandRefused(str(exc), 503) from None

    def loop_stats(self, window_s: float = 60.0) -> report.LoopStats:
        return self.loop.latency_stats(window_s) if self.loop is not None else report.LoopStats(window_s=window_s)

    # --- from the bus (control-loop and link threads) ---------------------------------------------
    def _on_battery(self, b: Battery) -> None:
        self.battery = b

    def _on_motor(self, m: MotorCommandSent) -> None:
        self._pwm_zero = not any(m.pwm)

    def _on_fault(self, f: FaultStatus) -> None:
        if not f.detected or f.motor is None:
            return
        with self._lock:
            if self.state not in AIRBORNE - {S.FAULT_RECOVERY} or (self.faults and self.faults[-1].t_s == f.t_detect_s):
                return
            self.faults.append(report.FaultRecord(f.motor, f.t_detect_s, round(f.confidence, 3), f.detector))
            if self.executor is not None:
                self.executor.pause()
            self._recovery_reached = False
            self._note(f"rotor fault: motor {f.motor} (confidence {f.confidence:.2f})", "auto", "fault", f.motor)
            how = "spinning on the three motors left" if self.recover_spin else "on the three motors left, heading held"
            self._go(S.FAULT_RECOVERY, f"motor {f.motor} failed: {how}, to the recovery point", "auto")

    def _on_link(self, ev: LinkEvent) -> None:
        if self._closed.is_set():
            return
        with self._lock:
            if not ev.connected and self.state not in (S.DISCONNECTED, S.CONNECTING):
                self._before_loss, self._lost_at, self._resume_in = self.state, time.monotonic(), None
                if self.executor is not None:
                    self.executor.pause()
                self._go(S.DISCONNECTED, f"link lost ({ev.reason}); the vehicle's watchdog stops its motors", "auto")
            elif ev.connected and self.state == S.DISCONNECTED and self._before_loss is not None:
                prev, self._before_loss = self._before_loss, None
                self._link_back(prev)

    def _link_back(self, prev: SessionState) -> None:
        """The link is back after a loss in state `prev`: hold where it is, go on recovering, or (on the
        ground) disarm."""
        self._rest_ticks = 0
        lost_s = time.monotonic() - self._lost_at
        if prev == S.MISSION and lost_s < self.cfg.resume_after_loss_s:
            self._hold(restart=True)
            self._resume_in = SETTLE_TICKS
            self._go(S.HOLDING, f"link back after {lost_s:.1f} s: holding, then resuming the mission", "auto")
        elif prev in (S.HOLDING, S.MISSION, S.RETURNING, S.LANDING):
            self._hold(restart=True)
            longer = f" after {lost_s:.1f} s" if prev == S.MISSION else ""
            self._go(S.HOLDING, f"link back{longer}: holding where it is (resume to continue the mission)", "auto")
        elif prev == S.FAULT_RECOVERY:
            self._go(S.FAULT_RECOVERY, "link back: continuing the fault recovery", "auto")
        elif prev == S.EMERGENCY_STOPPED:
            self._go(S.EMERGENCY_STOPPED, "link back", "auto")
        else:
            self._quietly(self.link.disarm)
            self._idle()
            self._go(S.DISARMED, "link back", "auto")

    def _on_state(self, fs: FlightState) -> None:
        with self._lock:
            self._pos, self._yaw, self._sep = (fs.x, fs.y, fs.z), fs.yaw, fs.sep
            self._state_ticks += 1
            st = self.state
            if st in ON_THE_GROUND and fs.sep < REST_SEP_M:
                self._rest_ticks += 1
            elif st not in ON_THE_GROUND - {S.EMERGENCY_STOPPED}:
                self._rest_ticks = 0
            if st == S.MISSION:
                self._mission_tick(fs)
            elif st == S.HOLDING and self._resume_in is not None:
                self._settle()
            elif st == S.RETURNING and math.dist(self._pos, self.recovery) < RETURN_REACH_M:
                self._land("at the recovery point: landing", "auto")
            near = math.dist(self._pos[:2], self.recovery[:2]) < RECOVERY_REACH_M
            if st == S.FAULT_RECOVERY and not self._recovery_reached and near:
                self._recovery_reached = True
                self._note("recovery point reached", "auto", "fault")
            if self.state in (S.LANDING, S.FAULT_RECOVERY):
                self._still_ticks = self._still_ticks + 1 if (fs.sep < LANDED_SEP_M and self._pwm_zero) else 0
                if self._still_ticks >= LANDED_TICKS:
                    self._landed()
            self._failsafes()

    def _settle(self) -> None:
        """A tick of holding after a short link loss: the mission resumes once it has held long enough."""
        assert self._resume_in is not None
        self._resume_in -= 1
        if self._resume_in <= 0:
            self._resume_in = None
            self.resume(by="auto")

    def _mission_tick(self, fs: FlightState) -> None:
        ex = self.executor
        assert ex is not None
        cmd, event = ex.tick(fs.t_ns / 1e9, self._pos)
        if event:
            self._note(event, "auto", "waypoint")
            self._publish_mission_status(fs.t_ns)
        if cmd is not None:
            self._command(replace(cmd, recovery=self.recovery))
        if ex.done:
            then = ex.mission.on_complete
            if then == "land":
                self._land("mission complete: landing", "auto")
            elif then == "return":
                self._return("mission complete: returning", "auto")
            else:
                self._hold()
                self._go(S.HOLDING, "mission complete: holding", "auto")

    def _failsafes(self) -> None:
        due = failsafe(self.state, self._pos, self.battery, self.fence)
        if due is None:
            return
        self._note(due.event, "auto", due.kind)
        if due.action == "land":
            self._land(due.reason, "auto")
        else:
            self._return(due.reason, "auto")

    def _landed(self) -> None:
        self._quietly(self.link.disarm)
        self._idle()
        self.flight.landed_t = time.monotonic()
        self._go(S.LANDED, "touched down: disarmed", "auto")
        self._publish_mission_status(time.monotonic_ns())

    def _publish_mission_status(self, t_ns: int) -> None:
        with self._lock:
            ex = self.executor
            if ex is None:
                self.bus.publish(MissionStatus(t_ns=t_ns, mission_id=None, leg=0, of_legs=0, state="idle",
                                               distance_m=None, eta_s=None, energy_ok=True, reached=()))
                return
            p, left = self.flight.predicted, None
            if p is not None and self.flight.takeoff_t is not None:
                left = max(0.0, p.flight_time_s - (time.monotonic() - self.flight.takeoff_t))
            self.bus.publish(MissionStatus(t_ns=t_ns, mission_id=ex.mission_id, leg=ex.leg,
                                           of_legs=len(ex.mission.waypoints), state=ex.phase,
                                           distance_m=ex.distance_m(self._pos),
                                           eta_s=None if left is None else round(left, 1),
                                           energy_ok=self.battery.state == "ok",
                                           reached=tuple(ex.reached[i] for i in sorted(ex.reached)),
                                           predicted_energy_mAh=None if p is None else p.energy_mAh,
                                           predicted_flight_time_s=None if p is None else p.flight_time_s))

    # --- read-outs ------------------------------------------------------------------------------
    def status(self) -> report.VehicleSnapshot:
        with self._lock:
            ex = self.executor
            mission = None if ex is None else report.MissionProgress(
                ex.mission_id, ex.leg, len(ex.mission.waypoints), ex.phase,
                tuple(report.Reached(i + 1, e) for i, e in sorted(ex.reached.items())),
                tuple(i + 1 for i in ex.skipped))
            return report.VehicleSnapshot(
                state=self.state.value,
                link=report.LinkState(self.link.connected, self.link.uri or self.cfg.link),
                emulated=self.emulator is not None,
                position_m=tuple(round(v, 3) for v in self._pos),
                yaw_deg=round(math.degrees(self._yaw), 1),
                separation_m=round(self._sep, 3),
                battery=self.battery,
                mission=mission,
                faults=tuple(self.faults),
                geofence=report.Box(tuple(self.fence.min), tuple(self.fence.max)),
                recovery=tuple(self.recovery),
                calibrated=self._rest_ticks >= CALIBRATION_TICKS or self.state in AIRBORNE,
                flight=self.flight_summary(),
                terrain=self._known_terrain(),
            )

    def _known_terrain(self) -> tuple[report.TerrainBox, ...]:
        now = time.monotonic()
        self._terrain = [(o, until) for o, until in self._terrain if until > now]
        return tuple(report.TerrainBox((o.x_min, o.y_min, 0.0), (o.x_max, o.y_max, o.top_m), o.temp_c,
                                       round(until - now, 1)) for o, until in self._terrain)

    def flight_summary(self) -> report.FlightSummary:
        f = self.flight
        end = f.landed_t or time.monotonic()
        return report.FlightSummary(
            flight_time_s=None if f.takeoff_t is None else round(end - f.takeoff_t, 1),
            energy_mAh=round(self.battery.used_mAh - f.used_at_takeoff_mAh, 2),
            predicted_energy_mAh=None if f.predicted is None else f.predicted.energy_mAh,
            predicted_flight_time_s=None if f.predicted is None else f.predicted.flight_time_s,
        )
