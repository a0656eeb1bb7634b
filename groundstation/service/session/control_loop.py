"""The host control loop: each 100 Hz telemetry sample runs the flight core (N = 1) and sends the
motor command at once, in the thread that delivered the sample (no hand-off, no queue).

This is the loop the service runs; campaigns use the same flight core in lockstep instead. It
publishes `MotorCommandSent`, `FlightState` (the estimator's State), `Setpoint` and `FaultStatus`;
the session steers it with `command`.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from groundstation.adapters.link.vehicle import LinkError, VehicleLink
from groundstation.core.bus import Bus, Interval
from groundstation.core.flight.command import Command, apply_command
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.fault_monitor import DETECTORS
from groundstation.core.flight.params import FlightParams
from protocols.messages import FaultResiduals, FaultStatus, FlightState, MotorCommandSent, Setpoint, Telemetry
from protocols.status import LoopStats
from protocols.telemetry import SensorSample

TICK_S = 0.01
HISTORY_TICKS = 100 * 600
FAULT_RATE_HZ = 10.0  # FaultStatus between changes (a change goes out at once)


class ControlLoop:
    def __init__(self, bus: Bus, link: VehicleLink, core: FlightCore | None = None, detector: str = "beavis",
                 params: FlightParams | None = None, home_m: tuple[float, float] = (0.0, 0.0)) -> None:
        self.bus = bus
        self.link = link
        self.core = core or FlightCore(1, detector=detector, shadows=tuple(d for d in DETECTORS if d != detector),
                                       params=params)
        self.core.start_at(0, *home_m)
        self.detector = detector
        self.ticks = 0
        self.send_errors = 0
        self.late_ticks = 0  # commands sent more than one tick period after their telemetry
        self.telemetry_gaps = 0  # vehicle ticks whose telemetry never arrived
        # The last 10 minutes of ticks (sent at, latency, vehicle samples missing before it) in
        # preallocated arrays: 60 000 tuples would make every full garbage collection scan them.
        self._hist = np.zeros((HISTORY_TICKS, 3), dtype=np.int64)
        self._last_vehicle_ms: int | None = None
        self._lock = threading.Lock()
        self._fault_seen = False
        self._fault_every = Interval(1.0 / FAULT_RATE_HZ)
        self._subscription = bus.on(Telemetry, self._tick)

    def stop(self) -> None:
        self.bus.off(Telemetry, self._subscription)

    def command(self, cmd: Command) -> None:
        """Thread-safe: takes effect on the next tick."""
        with self._lock:
            apply_command(self.core, 0, cmd)

    def reset_faults(self) -> None:
        """Forget the fault monitor's verdict and evidence (after the motor was checked on the ground)."""
        with self._lock:
            self.core.reset_faults()
            self._fault_seen = False

    def _tick(self, tm: Telemetry) -> None:
        one = np.ones(1)
        sample = SensorSample(
            one * (tm.t_vehicle_ms / 1000.0), one * tm.gyro_z_dps, one * tm.acc_x_g, one * tm.acc_y_g, one * tm.acc_z_g,
            one * tm.zrange_mm, one * tm.flow_dx, one * tm.flow_dy, one * tm.flow_squal, one * tm.vbat_v)
        with self._lock:
            pwm = self.core.step(sample)[0]
        try:
            seq = self.link.send_motors(pwm)
        except LinkError:
            self.send_errors += 1
            return
        now = time.monotonic_ns()
        latency = now - tm.t_ns
        self.ticks += 1
        last = self._last_vehicle_ms
        gap = 0 if last is None else max(0, round((tm.t_vehicle_ms - last) / (TICK_S * 1000)) - 1)
        self._last_vehicle_ms = tm.t_vehicle_ms
        self.telemetry_gaps += gap
        self._hist[self.ticks % HISTORY_TICKS] = (now, latency, gap)
        if latency > TICK_S * 1e9:
            self.late_ticks += 1
        self.bus.publish(MotorCommandSent(t_ns=now, seq=seq, pwm=(int(pwm[0]), int(pwm[1]), int(pwm[2]), int(pwm[3])),
                                          tick_latency_ns=latency))
        self._publish(now)

    def _publish(self, now: int) -> None:
        s, sp, f = self.core.state, self.core.setpoints, self.core.faults
        mode = Mode(int(sp.mode[0]))
        self.bus.publish(FlightState(t_ns=now, x=float(s.x[0]), y=float(s.y[0]), z=float(s.z[0]), vx=float(s.vx[0]),
                                     vy=float(s.vy[0]), vz=float(s.vz[0]), yaw=float(s.yaw[0]), sep=float(s.sep[0]),
                                     mode=int(mode), wz=float(s.wz[0]), terrain=float(s.terrain[0])))
        target = (float(sp.target[0, 0]), float(sp.target[0, 1]), float(sp.target[0, 2]))
        self.bus.publish(Setpoint(t_ns=now, mode=mode.name.lower(), target=target,
                                  yaw=None if sp.heading_free[0] else float(sp.yaw[0]),
                                  follow_terrain=bool(sp.follow_terrain[0]), speed_mps=float(sp.speed[0]),
                                  duty_cap=float(sp.duty_cap[0])))
        detected = bool(f.detected[0])
        if self._fault_every.due(now) or detected != self._fault_seen:
            self._fault_seen = detected
            self.bus.publish(FaultStatus(t_ns=now, detector=self.detector, detected=detected,
                                         motor=int(f.motor[0]) + 1 if detected else None,
                                         t_detect_s=float(f.t_detect[0]) if detected else None,
                                         confidence=float(f.confidence[0]),
                                         mode="fault-tolerant" if mode == Mode.RECOVER else "normal"))
            stats = [(m.name, name, float(v[0]), threshold)
                     for m in (self.core.monitor, *self.core.shadows) for name, v, threshold in m.statistics()]
            detectors, names, values, thresholds = zip(*stats, strict=True)
            self.bus.publish(FaultResiduals(t_ns=now, active=self.detector, detectors=detectors, names=names,
                                            values=values, thresholds=thresholds))

    def latency_stats(self, window_s: float = 600.0) -> LoopStats:
        """Telemetry-to-command latency over the last window_s; a late tick is one answered after
        the next sample was due (10 ms), a gap a vehicle sample that never arrived."""
        since = time.monotonic_ns() - int(window_s * 1e9)
        rows = self._hist[(self._hist[:, 0] >= since) & (self._hist[:, 0] > 0)]
        lat = rows[:, 1] / 1e6
        late = rows[lat > TICK_S * 1000]

        def pct(q: float) -> float | None:
            return round(float(np.percentile(lat, q)), 3) if lat.size else None

        return LoopStats(
            window_s=window_s,
            ticks=int(lat.size),
            late_ticks=int(late.shape[0]),
            late=tuple((round(float(r[0]) / 1e9, 4), round(float(r[1]) / 1e6, 1)) for r in late[-200:]),
            telemetry_gaps=int(rows[:, 2].sum()),
            send_errors=self.send_errors,
            ticks_total=self.ticks,
            latency_ms={"p50": pct(50), "p99": pct(99), "max": round(float(lat.max()), 3) if lat.size else None},
        )
