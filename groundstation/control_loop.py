"""The host control loop: each 100 Hz telemetry sample runs the flight core (N = 1) and sends the
motor command at once, in the thread that delivered the sample (no hand-off, no queue).

This is the loop the service runs; campaigns use the same flight core in lockstep instead.
"""

from __future__ import annotations

import time

import numpy as np

from groundstation.bus import Bus
from groundstation.flight.core import FlightCore
from groundstation.link import LinkError, VehicleLink
from protocols.messages import FlightState, MotorCommandSent, Telemetry
from protocols.telemetry import SensorSample


class ControlLoop:
    def __init__(self, bus: Bus, link: VehicleLink, core: FlightCore | None = None) -> None:
        self.bus = bus
        self.link = link
        self.core = core or FlightCore(1)
        self.ticks = 0
        self.send_errors = 0
        bus.on(Telemetry.TOPIC, self._tick)

    def stop(self) -> None:
        self.bus.off(Telemetry.TOPIC, self._tick)

    def _tick(self, tm: Telemetry) -> None:
        one = np.ones(1)
        sample = SensorSample(
            one * (tm.t_vehicle_ms / 1000.0), one * tm.gyro_z_dps, one * tm.acc_x_g, one * tm.acc_y_g, one * tm.acc_z_g,
            one * tm.zrange_mm, one * tm.flow_dx, one * tm.flow_dy, one * tm.flow_squal, one * tm.vbat_v)
        pwm = self.core.step(sample)[0]
        try:
            seq = self.link.send_motors(pwm)
        except LinkError:
            self.send_errors += 1
            return
        now = time.monotonic_ns()
        self.ticks += 1
        self.bus.publish(MotorCommandSent(now, seq, tuple(int(p) for p in pwm), now - tm.t_ns))
        s = self.core.state
        self.bus.publish(FlightState(now, float(s.x[0]), float(s.y[0]), float(s.z[0]), float(s.vx[0]), float(s.vy[0]),
                                     float(s.vz[0]), float(s.yaw[0]), float(s.sep[0]), int(self.core.setpoints.mode[0])))
