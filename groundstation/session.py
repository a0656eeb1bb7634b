"""The flight session: one vehicle's life from connecting to landing, as an explicit state machine
around the link and the control loop, with the mission executor, the energy monitor and the
failsafes (link loss, rotor fault, geofence, low and critical battery).

Commands come from the API (or `fly`) and are refused with a reason when the state does not allow
them; automatic transitions come from the bus. Every transition is published as a SessionEvent.
The per-tick work runs in the control loop's thread right after each motor command is sent.
"""

from __future__ import annotations

import math
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field, replace
from enum import Enum

import numpy as np

from groundstation.bus import Bus
from groundstation.control_loop import Command, ControlLoop
from groundstation.emulator import Emulator, EmulatorError
from groundstation.energy import BatteryMonitor, DutyCycleMeter, EnergyProfile, estimate_mission
from groundstation.executor import MissionExecutor
from groundstation.flight.controller import Mode
from groundstation.link import LOST_AFTER_S, LinkError, VehicleLink
from groundstation.mission import RETURN_SPEED_MPS, TOF_MAX_M, TOF_MIN_M, Geofence, Mission
from groundstation.recorder import Recorder
from protocols.messages import FaultStatus, FlightState, LinkEvent, MissionStatus, MotorCommandSent, SessionEvent, Telemetry


class SessionState(str, Enum):
    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    DISARMED = "disarmed"
    ARMED = "armed"  # on the ground, motors enabled, idle
    HOLDING = "holding"
    MISSION = "mission"
    RETURNING = "returning"
    FAULT_RECOVERY = "fault_recovery"
    LANDING = "landing"
    LANDED = "landed"  # touched down and disarmed
    EMERGENCY_STOPPED = "emergency_stopped"


S = SessionState
AIRBORNE = {S.HOLDING, S.MISSION, S.RETURNING, S.FAULT_RECOVERY, S.LANDING}
_ANY_LOSS = {S.DISCONNECTED, S.EMERGENCY_STOPPED}
TRANSITIONS: dict[SessionState, set[SessionState]] = {
    S.DISCONNECTED: {S.CONNECTING, S.DISARMED, S.HOLDING, S.FAULT_RECOVERY, S.EMERGENCY_STOPPED},
    S.CONNECTING: {S.DISARMED, S.DISCONNECTED},
    S.DISARMED: {S.ARMED} | _ANY_LOSS,
    S.ARMED: {S.DISARMED, S.HOLDING, S.MISSION} | _ANY_LOSS,
    S.HOLDING: {S.MISSION, S.RETURNING, S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS,
    S.MISSION: {S.HOLDING, S.RETURNING, S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS,
    S.RETURNING: {S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS,
    S.LANDING: {S.LANDED, S.RETURNING, S.FAULT_RECOVERY} | _ANY_LOSS,
    S.FAULT_RECOVERY: {S.LANDED} | _ANY_LOSS,
    S.LANDED: {S.ARMED, S.DISARMED} | _ANY_LOSS,
    S.EMERGENCY_STOPPED: {S.ARMED, S.DISARMED, S.DISCONNECTED},
}

DEFAULT_FENCE = Geofence(min=(-5.0, -5.0, 0.0), max=(5.0, 5.0, TOF_MAX_M))
CALIBRATION_TICKS = 100  # 1 s at rest on the floor before take-off: the estimator learns the biases
LANDED_TICKS = 50
RETURN_REACH_M = 0.25
RECOVERY_REACH_M = 0.5  # fault recovery on two motors: the campaign's "recovered" radius


_PARAM_RANGE = {"uint8_t": (0, 255), "uint16_t": (0, 65535), "uint32_t": (0, 2**32 - 1), "int8_t": (-128, 127),
                "int16_t": (-32768, 32767), "int32_t": (-(2**31), 2**31 - 1), "float": (-3.4e38, 3.4e38), "FP16": (-65504, 65504)}


class CommandRefused(Exception):
    """A command the session cannot carry out now; `reason` says why (HTTP 409)."""

    def __init__(self, reason: str, status: int = 409) -> None:
        super().__init__(reason)
        self.reason = reason
        self.status = status


@dataclass
class SessionConfig:
    link: str = "sim"  # "sim" starts the emulated firmware; anything else is a cflib URI
    detector: str = "beavis"
    seed: int = 0
    sim_battery_pct: float = 100.0
    log_dir: str | None = None
    link_timeout_s: float = LOST_AFTER_S
    profile: EnergyProfile = field(default_factory=EnergyProfile)


@dataclass
class _Flight:
    takeoff_t: float | None = None
    landed_t: float | None = None
    used_at_takeoff_mAh: float = 0.0
    predicted: dict | None = None


class Session:
    def __init__(self, bus: Bus, cfg: SessionConfig | None = None) -> None:
        self.bus = bus
        self.cfg = cfg or SessionConfig()
        self.state = S.DISCONNECTED
        self.emulator: Emulator | None = None
        self.link = VehicleLink(bus, tempfile.mkdtemp(prefix="beavis-toc-"), lost_after_s=self.cfg.link_timeout_s)
        self.loop: ControlLoop | None = None
        self.recorder: Recorder | None = None
        self.battery = BatteryMonitor(self.cfg.profile)
        self.duty = DutyCycleMeter()
        self.executor: MissionExecutor | None = None
        self.fence = DEFAULT_FENCE
        self.recovery = (0.0, 0.0, 1.0)
        self.recover_spin = True  # the mission's `fault_recovery`
        self.faults: list[dict] = []
        self.flight = _Flight()
        self._lock = threading.RLock()
        self._pos = (0.0, 0.0, 0.0)
        self._yaw = 0.0
        self._sep = 0.0
        self._vbat = 0.0
        self._rest_ticks = 0
        self._still_ticks = 0
        self._ticks = 0
        self._pwm_zero = True
        self._before_loss: SessionState | None = None
        self._last_mission_status: tuple = ()
        self._recovery_reached = False
        self._closed = threading.Event()
        self._retry: threading.Thread | None = None
        bus.on(Telemetry.TOPIC, self._on_telemetry)
        bus.on(MotorCommandSent.TOPIC, self._on_motor)
        bus.on(FlightState.TOPIC, self._on_state)
        bus.on(FaultStatus.TOPIC, self._on_fault)
        bus.on(LinkEvent.TOPIC, self._on_link)

    # --- life cycle ----------------------------------------------------------------------------
    def start(self, timeout_s: float = 20.0, retry_s: float | None = None) -> None:
        """Connect (starting the emulator for link "sim"). Unreachable: CommandRefused, or with
        `retry_s` the session stays disconnected and keeps trying every retry_s in the background
        (a vehicle switched on after the station, a radio plugged in late)."""
        if self.cfg.log_dir:
            self.recorder = Recorder(self.bus, self.cfg.log_dir)
        try:
            if self.cfg.link == "sim":
                self.emulator = Emulator(seed=self.cfg.seed, battery_pct=self.cfg.sim_battery_pct)
            self._connect(timeout_s)
        except (LinkError, EmulatorError) as exc:
            if retry_s is None or self.emulator is not None:
                raise CommandRefused(str(exc), 503) from None
            self._retry = threading.Thread(target=self._keep_trying, args=(retry_s, timeout_s), name="session-connect", daemon=True)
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
        with self._lock:
            self._go(S.DISARMED, f"connected to {uri}", "auto")

    def _keep_trying(self, retry_s: float, timeout_s: float) -> None:
        while not self._closed.wait(retry_s):
            try:
                self._connect(timeout_s)
                return
            except LinkError:
                continue

    def close(self) -> None:
        self._closed.set()
        if self._retry is not None:
            self._retry.join(timeout=30.0)
        if self.loop is not None:
            self.loop.stop()
        try:
            if self.link.connected:
                self.link.disarm()
        except LinkError:
            pass
        self.link.close()
        if self.emulator is not None:
            self.emulator.stop()
        if self.recorder is not None:
            self.recorder.close()

    # --- state machine -------------------------------------------------------------------------
    def _go(self, to: SessionState, reason: str, by: str) -> None:
        if to not in TRANSITIONS[self.state]:
            raise CommandRefused(f"cannot go from {self.state.value} to {to.value}")
        frm, self.state = self.state, to
        self._event(frm, to, reason, by)

    def _event(self, frm: SessionState, to: SessionState, reason: str, by: str, kind: str = "transition", motor: int | None = None) -> None:
        self.bus.publish(SessionEvent(time.monotonic_ns(), frm.value, to.value, reason, by, kind, motor))

    def _need(self, allowed: set[SessionState], what: str) -> None:
        if self.state not in allowed:
            names = ", ".join(sorted(s.value for s in allowed))
            raise CommandRefused(f"{what} is not possible while {self.state.value} (only while {names})")

    def _command(self, cmd: Command) -> None:
        assert self.loop is not None
        self.loop.command(replace(cmd, recover_spin=self.recover_spin))

    def _hold_here(self, restart: bool = False) -> None:
        self._command(Command(Mode.HOLD, self._pos, self._yaw, 0.3, 1.0, False, self.recovery, restart))

    # --- commands ------------------------------------------------------------------------------
    def arm(self, by: str = "pilot") -> None:
        with self._lock:
            self._need({S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED}, "arm")
            if self.battery.state == "critical":
                raise CommandRefused(f"battery critical ({self.battery.charge_pct:.0f}%): charge it before arming")
            if self.loop.core.faults.detected[0]:
                motor = int(self.loop.core.faults.motor[0]) + 1
                raise CommandRefused(f"motor {motor} failed in flight: check it, then clear_faults before arming")
            self.link.arm()
            self._command(Command(Mode.IDLE, recovery=self.recovery))
            self._go(S.ARMED, "armed", by)

    def disarm(self, by: str = "pilot") -> None:
        with self._lock:
            self._need({S.ARMED, S.LANDED, S.EMERGENCY_STOPPED, S.DISARMED}, "disarm")
            self.link.disarm()
            self._command(Command(Mode.IDLE))
            if self.state != S.DISARMED:
                self._go(S.DISARMED, "disarmed", by)

    def clear_faults(self, by: str = "pilot") -> None:
        """On the ground, after the failed motor was checked: the fault monitor starts afresh."""
        with self._lock:
            self._need({S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED}, "clearing faults")
            self.loop.reset_faults()
            for f in self.faults:
                f["cleared"] = True
            self._event(self.state, self.state, "rotor faults cleared", by, "fault")

    def _check_calibrated(self) -> None:
        if self._rest_ticks < CALIBRATION_TICKS:
            raise CommandRefused(f"still calibrating on the floor ({self._rest_ticks / 100:.1f} of {CALIBRATION_TICKS / 100:.1f} s); try again in a moment")

    def _start_flight(self) -> None:
        self.flight = _Flight(takeoff_t=time.monotonic(), used_at_takeoff_mAh=self.battery.used_mAh)

    def takeoff(self, height_m: float, by: str = "pilot") -> None:
        with self._lock:
            self._need({S.ARMED}, "take-off")
            if not (math.isfinite(height_m) and TOF_MIN_M <= height_m <= TOF_MAX_M):
                raise CommandRefused(f"height_m must be within {TOF_MIN_M}..{TOF_MAX_M} m, got {height_m}", 422)
            self._check_calibrated()
            x, y, _ = self._pos
            self.fence, self.recovery = DEFAULT_FENCE, (x, y, min(1.0, height_m))
            self.recover_spin = True
            self._command(Command(Mode.HOLD, (x, y, height_m), self._yaw, 0.3, 1.0, False, self.recovery))
            self._start_flight()
            self._go(S.HOLDING, f"take-off to {height_m:.2f} m", by)

    def check_mission(self, mission: Mission) -> dict:
        z = self._pos[2] if self.state in AIRBORNE else 0.0
        est = estimate_mission(mission, self.battery.charge_pct, start=(self._pos[0], self._pos[1], z), profile=self.cfg.profile)
        return asdict(est)

    def start_mission(self, mission: Mission, mission_id: str | None = None, override_energy: bool = False, by: str = "pilot") -> dict:
        with self._lock:
            self._need({S.ARMED, S.HOLDING}, "starting a mission")
            if self.state == S.ARMED:
                self._check_calibrated()
            if not mission.geofence.contains(self._pos, margin=0.05):
                raise CommandRefused(f"the vehicle at {tuple(round(v, 2) for v in self._pos)} is outside the mission's geofence")
            check = self.check_mission(mission)
            if not check["feasible"] and not override_energy:
                raise CommandRefused(f"not enough energy: {check['message']}; start with override_energy to fly anyway")
            self.fence, self.recovery = mission.geofence, tuple(mission.recovery)
            self.recover_spin = mission.fault_recovery == "spin"
            start = (self._pos[0], self._pos[1], self._pos[2])
            self.executor = MissionExecutor(mission, mission_id, start)
            if self.state == S.ARMED:
                self._start_flight()
            self.flight.predicted = check
            self._command(Command(Mode.HOLD, self._pos, self._yaw, 0.3, 1.0, False, self.recovery))
            self._go(S.MISSION, f"mission {mission_id or mission.name or ''} started ({len(mission.waypoints)} waypoints)".replace("  ", " "), by)
            return check

    def pause(self, by: str = "pilot") -> None:
        with self._lock:
            self._need({S.MISSION}, "pause")
            self.executor.pause()
            self._hold_here()
            self._go(S.HOLDING, "mission paused", by)

    def resume(self, by: str = "pilot") -> None:
        with self._lock:
            self._need({S.HOLDING}, "resume")
            if self.executor is None or self.executor.done:
                raise CommandRefused("there is no paused mission to resume")
            self.executor.resume()
            self._go(S.MISSION, f"mission resumed at waypoint {self.executor.leg + 1}", by)

    def skip(self, by: str = "pilot") -> None:
        with self._lock:
            self._need({S.MISSION, S.HOLDING}, "skip")
            if self.executor is None or self.executor.done:
                raise CommandRefused("there is no mission to skip a waypoint of")
            self.executor.skip()
            self._event(self.state, self.state, f"skipped to waypoint {self.executor.leg + 1}", by, "waypoint")

    def return_home(self, by: str = "pilot", reason: str = "return to the recovery point") -> None:
        with self._lock:
            self._need({S.HOLDING, S.MISSION, S.LANDING}, "return")
            self._return(reason, by)

    def _return(self, reason: str, by: str) -> None:
        if self.executor is not None:
            self.executor.pause()
        self._command(Command(Mode.GOTO, self.recovery, self._yaw, RETURN_SPEED_MPS, 1.0, False, self.recovery))
        self._go(S.RETURNING, reason, by)

    def land(self, by: str = "pilot", reason: str = "landing") -> None:
        with self._lock:
            self._need({S.HOLDING, S.MISSION, S.RETURNING}, "land")
            self._land(reason, by)

    def _land(self, reason: str, by: str) -> None:
        if self.executor is not None:
            self.executor.pause()
        self._command(Command(Mode.DESCEND, self._pos, self._yaw, 0.3, 1.0, False, self.recovery))
        self._still_ticks = 0
        self._go(S.LANDING, reason, by)

    def emergency_stop(self, by: str = "pilot") -> None:
        with self._lock:
            self._need(set(S) - {S.DISCONNECTED, S.CONNECTING, S.EMERGENCY_STOPPED}, "emergency stop")
            self.link.emergency_stop()
            self._command(Command(Mode.IDLE))
            if self.executor is not None:
                self.executor.pause()
            self._go(S.EMERGENCY_STOPPED, "emergency stop: motors off, disarmed", by)

    # --- the vehicle's params and the emulated world --------------------------------------------
    def params(self) -> dict[str, dict]:
        try:
            return self.link.params()
        except LinkError as exc:
            raise CommandRefused(str(exc), 503) from None

    def set_param(self, name: str, value: float) -> float:
        known = self.params().get(name)
        if known is None:
            raise CommandRefused(f"the vehicle has no parameter {name!r}", 404)
        lo, hi = _PARAM_RANGE.get(known["type"], (-math.inf, math.inf))
        if not (math.isfinite(value) and lo <= value <= hi and (known["type"] in ("float", "double", "FP16") or value == int(value))):
            raise CommandRefused(f"{name} is {known['type']}: {value} does not fit (range {lo}..{hi})", 422)
        try:
            return self.link.set_param(name, value)
        except KeyError:
            raise CommandRefused(f"the vehicle has no parameter {name!r}", 404) from None
        except PermissionError as exc:
            raise CommandRefused(str(exc), 403) from None
        except LinkError as exc:
            raise CommandRefused(str(exc), 503) from None

    def _emulated(self) -> Emulator:
        if self.emulator is None:
            raise CommandRefused("fault injection works on the emulated vehicle only (serve --link sim)")
        return self.emulator

    def inject(self, kind: str, **kw: float) -> None:
        """Emulated vehicle only: "motor" (over the radio), "gust", "obstacle", "link_cut"."""
        emu = self._emulated()
        try:
            if kind == "motor":
                self.link.inject_fault(int(kw["motor"]), float(kw.get("health", 0.0)))
            elif kind == "gust":
                emu.send(f"gust {kw['vx_mps']} {kw['vy_mps']} {kw['duration_s']}")
            elif kind == "obstacle":
                emu.send("obstacle " + " ".join(str(kw[k]) for k in ("x_min", "x_max", "y_min", "y_max", "top_m", "duration_s")))
            elif kind == "link_cut":
                emu.send(f"cut {kw['duration_s']}")
            else:
                raise CommandRefused(f"unknown fault {kind!r}", 404)
        except (LinkError, EmulatorError) as exc:
            raise CommandRefused(str(exc), 503) from None
        self._event(self.state, self.state, f"injected {kind} {kw}", "pilot", "fault")

    def truth(self) -> dict:
        try:
            return self._emulated().truth()
        except EmulatorError as exc:
            raise CommandRefused(str(exc), 503) from None

    # --- from the bus (control-loop and link threads) ---------------------------------------------
    def _on_telemetry(self, tm: Telemetry) -> None:
        self._vbat = tm.vbat_v

    def _on_motor(self, m: MotorCommandSent) -> None:
        sp = self.loop.core.setpoints if self.loop else None
        pwm = np.asarray(m.pwm, dtype=float)
        self._pwm_zero = not pwm.any()
        self.battery.update(m.t_ns / 1e9, self._vbat, pwm, float(sp.duty_cap[0]) if sp is not None else 1.0)
        self.duty.add(pwm)
        self._ticks += 1
        if self._ticks % 10 == 0:
            self.bus.publish(self.battery.message(m.t_ns))
        if self._ticks % 100 == 0:
            self.bus.publish(self.duty.message(m.t_ns))

    def _on_fault(self, f: FaultStatus) -> None:
        if not f.detected:
            return
        with self._lock:
            if self.state in AIRBORNE - {S.FAULT_RECOVERY} and (not self.faults or self.faults[-1]["t_s"] != f.t_detect_s):
                self.faults.append({"motor": f.motor, "t_s": f.t_detect_s, "confidence": round(f.confidence, 3), "detector": f.detector})
                if self.executor is not None:
                    self.executor.pause()
                self._recovery_reached = False
                self._event(self.state, self.state, f"rotor fault: motor {f.motor} (confidence {f.confidence:.2f})", "auto", "fault", f.motor)
                how = "spinning on the three motors left" if self.recover_spin else "on the three motors left, heading held"
                self._go(S.FAULT_RECOVERY, f"motor {f.motor} failed: {how}, to the recovery point", "auto")

    def _on_link(self, ev: LinkEvent) -> None:
        if self._closed.is_set():
            return
        with self._lock:
            if not ev.connected and self.state not in (S.DISCONNECTED, S.CONNECTING):
                self._before_loss = self.state
                if self.executor is not None:
                    self.executor.pause()
                self._go(S.DISCONNECTED, f"link lost ({ev.reason}); the vehicle's watchdog stops its motors", "auto")
            elif ev.connected and self.state == S.DISCONNECTED and self._before_loss is not None:
                prev, self._before_loss = self._before_loss, None
                self._rest_ticks = 0
                if prev in (S.HOLDING, S.MISSION, S.RETURNING, S.LANDING):
                    self._hold_here(restart=True)
                    self._go(S.HOLDING, "link back: holding where it is (resume to continue the mission)", "auto")
                elif prev == S.FAULT_RECOVERY:
                    self._go(S.FAULT_RECOVERY, "link back: continuing the fault recovery", "auto")
                elif prev == S.EMERGENCY_STOPPED:
                    self._go(S.EMERGENCY_STOPPED, "link back", "auto")
                else:
                    try:
                        self.link.disarm()
                    except LinkError:
                        pass
                    self._command(Command(Mode.IDLE))
                    self._go(S.DISARMED, "link back", "auto")

    def _on_state(self, fs: FlightState) -> None:
        with self._lock:
            self._pos, self._yaw, self._sep = (fs.x, fs.y, fs.z), fs.yaw, fs.sep
            st = self.state
            if st in (S.DISARMED, S.ARMED, S.LANDED, S.EMERGENCY_STOPPED) and fs.sep < 0.06:
                self._rest_ticks += 1
            elif st not in (S.DISARMED, S.ARMED, S.LANDED):
                self._rest_ticks = 0
            if st == S.MISSION:
                self._mission_tick(fs)
            elif st == S.RETURNING:
                d = math.dist(self._pos, self.recovery)
                if d < RETURN_REACH_M:
                    self._land("at the recovery point: landing", "auto")
            if st == S.FAULT_RECOVERY and not self._recovery_reached and math.dist(self._pos[:2], self.recovery[:2]) < RECOVERY_REACH_M:
                self._recovery_reached = True
                self._event(st, st, "recovery point reached", "auto", "fault")
            if self.state in (S.LANDING, S.FAULT_RECOVERY):
                self._still_ticks = self._still_ticks + 1 if (fs.sep < 0.08 and self._pwm_zero) else 0
                if self._still_ticks >= LANDED_TICKS:
                    self._landed()
            self._failsafes()
            if self._ticks % 50 == 0:
                self._publish_mission_status(fs.t_ns)

    def _mission_tick(self, fs: FlightState) -> None:
        ex = self.executor
        cmd, event = ex.tick(fs.t_ns / 1e9, self._pos)
        if event:
            self._event(self.state, self.state, event, "auto", "waypoint")
            self._publish_mission_status(fs.t_ns)
        if cmd is not None:
            self._command(Command(cmd.mode, cmd.target, cmd.yaw_rad, cmd.speed_mps, cmd.duty_cap, cmd.follow_terrain, self.recovery))
        if ex.done:
            then = ex.mission.on_complete
            if then == "land":
                self._land("mission complete: landing", "auto")
            elif then == "return":
                self._return("mission complete: returning", "auto")
            else:
                self._hold_here()
                self._go(S.HOLDING, "mission complete: holding", "auto")

    def _failsafes(self) -> None:
        st = self.state
        breach = self.fence.breach(self._pos) if st in (S.HOLDING, S.MISSION) else None
        if breach:
            self._event(st, st, f"geofence breach: {breach}", "auto", "geofence")
            self._return("geofence breach: returning", "auto")
            return
        battery = self.battery.state
        if battery == "critical" and st in (S.HOLDING, S.MISSION, S.RETURNING):
            self._event(st, st, f"battery critical ({self.battery.charge_pct:.1f}%)", "auto", "battery")
            self._land("battery critical: landing here", "auto")
        elif battery == "low" and st in (S.HOLDING, S.MISSION):
            self._event(st, st, f"battery low ({self.battery.charge_pct:.1f}%)", "auto", "battery")
            self._return("battery low: returning to the recovery point", "auto")

    def _landed(self) -> None:
        try:
            self.link.disarm()
        except LinkError:
            pass
        self._command(Command(Mode.IDLE))
        self.flight.landed_t = time.monotonic()
        self._go(S.LANDED, "touched down: disarmed", "auto")
        self._publish_mission_status(time.monotonic_ns())

    def _publish_mission_status(self, t_ns: int) -> None:
        ex = self.executor
        if ex is None:
            msg = MissionStatus(t_ns, None, 0, 0, "idle", None, None, True, ())
        else:
            left = None
            if self.flight.predicted and self.flight.takeoff_t is not None:
                left = max(0.0, self.flight.predicted["flight_time_s"] - (time.monotonic() - self.flight.takeoff_t))
            energy_ok = self.battery.state == "ok"
            msg = MissionStatus(t_ns, ex.mission_id, ex.leg, len(ex.mission.waypoints), ex.phase, ex.distance_m(self._pos),
                                None if left is None else round(left, 1), energy_ok, tuple(ex.reached[i] for i in sorted(ex.reached)))
        self.bus.publish(msg)

    # --- read-outs ------------------------------------------------------------------------------
    def status(self) -> dict:
        with self._lock:
            ex = self.executor
            return {
                "state": self.state.value,
                "link": {"connected": self.link.connected, "uri": self.link.uri or self.cfg.link},
                "emulated": self.emulator is not None,
                "position_m": [round(v, 3) for v in self._pos],
                "yaw_deg": round(math.degrees(self._yaw), 1),
                "separation_m": round(self._sep, 3),
                "battery": {"vbat_v": round(self.battery.vbat_v, 3), "charge_pct": round(self.battery.charge_pct, 1),
                            "current_a": round(self.battery.current_a, 3), "used_mAh": round(self.battery.used_mAh, 2),
                            "remaining_s": self.battery.remaining_s(), "state": self.battery.state},
                "mission": None if ex is None else {
                    "mission_id": ex.mission_id, "leg": ex.leg, "of_legs": len(ex.mission.waypoints), "phase": ex.phase,
                    "reached": [{"waypoint": i + 1, "error_m": e} for i, e in sorted(ex.reached.items())],
                    "skipped": [i + 1 for i in ex.skipped]},
                "faults": list(self.faults),
                "geofence": {"min": list(self.fence.min), "max": list(self.fence.max)},
                "recovery": list(self.recovery),
                "calibrated": self._rest_ticks >= CALIBRATION_TICKS or self.state in AIRBORNE,
                "flight": self.flight_summary(),
            }

    def flight_summary(self) -> dict:
        f = self.flight
        end = f.landed_t or time.monotonic()
        return {
            "flight_time_s": None if f.takeoff_t is None else round(end - f.takeoff_t, 1),
            "energy_mAh": round(self.battery.used_mAh - f.used_at_takeoff_mAh, 2),
            "predicted_energy_mAh": None if f.predicted is None else f.predicted["energy_mAh"],
            "predicted_flight_time_s": None if f.predicted is None else f.predicted["flight_time_s"],
        }
