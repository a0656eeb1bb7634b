"""The battery as the station sees it: charge, current and remaining time, and the bus component
that keeps them from the telemetry and the motor commands and publishes `/vehicle/battery`.

The vehicle measures its battery voltage but not its current, so the current is estimated from
the motor commands sent (mission/energy.py's model), and the charge is counted from a start read
off the resting voltage: a 1S LiPo's resting curve is flat between 20 and 80 %, so voltage alone
would be a poor fuel gauge in flight (it still caps the count).
"""

from __future__ import annotations

import numpy as np

from groundstation.core.bus import Bus
from groundstation.core.mission.energy import EnergyProfile, motor_current_a
from protocols.messages import Battery, MotorCommandSent, Setpoint, Telemetry
from protocols.states import BatteryState

RATE_HZ = 10.0

# Resting voltage of a typical 1S LiPo against charge (cell datasheets; the station's assumption,
# which the emulated vehicle's cell happens to share).
_SOC = np.array([0.00, 0.03, 0.06, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.00])
_OCV_V = np.array([3.00, 3.30, 3.53, 3.65, 3.72, 3.76, 3.79, 3.82, 3.86, 3.92, 3.98, 4.07, 4.20])


def charge_from_voltage(v_rest: float) -> float:
    """State of charge (0..1) of a resting cell."""
    return float(np.interp(v_rest, _OCV_V, _SOC))


class BatteryMonitor:
    """Charge, current and remaining time from the voltage and the motor commands."""

    def __init__(self, profile: EnergyProfile | None = None) -> None:
        self.p = profile or EnergyProfile()
        self.vbat_v = 0.0
        self.v_rest_filtered = 0.0  # the measured voltage plus the estimated sag, low-passed
        self.start_charge: float | None = None  # 0..1, set from the first resting voltage
        self.used_mAh = 0.0
        self.current_a = 0.0
        self.duty_cap = 1.0
        self._t_last: float | None = None
        self._recent = np.zeros((1000, 2))  # (motor current, motors on) of the last 10 s of ticks
        self._n = 0

    def update(self, t_s: float, vbat_v: float, pwm: np.ndarray, duty_cap: float) -> None:
        """One control tick: the voltage just measured and the PWM just sent."""
        if vbat_v <= 0.0:
            return
        motor = motor_current_a(pwm, self.p)
        self.current_a = self.p.base_current_a + motor
        # The sag is added back before filtering: a filtered voltage paired with the present current
        # would read a cell that just stopped a full-power burst as nearly empty.
        v_rest = vbat_v + self.current_a * self.p.internal_resistance_ohm
        if self.start_charge is None:
            self.start_charge = charge_from_voltage(v_rest)
            self.v_rest_filtered = v_rest
        dt = 0.0 if self._t_last is None else min(max(t_s - self._t_last, 0.0), 5.0)
        self._t_last = t_s
        self.used_mAh += self.current_a * dt / 3.6
        self.vbat_v = vbat_v
        self.v_rest_filtered += (v_rest - self.v_rest_filtered) * min(1.0, dt / 2.0)
        self.duty_cap = duty_cap
        self._recent[self._n % len(self._recent)] = (motor, float(np.any(np.asarray(pwm) > 0)))
        self._n += 1

    @property
    def charge_pct(self) -> float:
        if self.start_charge is None:
            return 0.0
        counted = self.start_charge - self.used_mAh / self.p.capacity_mAh
        # The cell's resting voltage bounds the count from above: a count that drifted high must
        # not keep an empty cell flying.
        rest = charge_from_voltage(self.v_rest_filtered)
        return 100.0 * max(0.0, min(counted, rest + 0.15))

    def remaining_s(self) -> float | None:
        """Flight time left: at the last 10 s's draw while the motors ran, scaled to the active duty
        cap; with the motors still (on the ground), at hover's draw, which is what a pilot about to
        take off asks (the idle draw would promise hours: 689 min on a full cell against 17 flown)."""
        if self._n == 0:
            return None
        motor = self._recent[: min(self._n, len(self._recent))]
        on = motor[:, 1] > 0
        motor_on_a = float(motor[on, 0].mean()) if on.any() else self.p.hover_motor_current_a
        draw = self.p.base_current_a + motor_on_a * self.duty_cap
        left_mAh = max(0.0, self.charge_pct - self.p.critical_pct) / 100.0 * self.p.capacity_mAh
        return 3.6 * left_mAh / draw

    @property
    def state(self) -> BatteryState:
        pct = self.charge_pct
        if self.start_charge is None or pct > self.p.low_pct:
            return BatteryState.OK
        return BatteryState.LOW if pct > self.p.critical_pct else BatteryState.CRITICAL

    def message(self, t_ns: int) -> Battery:
        rem = self.remaining_s()
        return Battery(t_ns=t_ns, vbat_v=round(self.vbat_v, 3), charge_pct=round(self.charge_pct, 2),
                       current_a=round(self.current_a, 4), used_mAh=round(self.used_mAh, 3),
                       remaining_s=None if rem is None else round(rem, 1), state=self.state)


class BatteryMeter:
    """On the bus: counts each motor command sent against the latest voltage and duty cap, and
    publishes the battery at 10 Hz."""

    def __init__(self, bus: Bus, profile: EnergyProfile | None = None) -> None:
        self.bus = bus
        self.monitor = BatteryMonitor(profile)
        self._vbat = 0.0
        self._duty_cap = 1.0
        bus.on(Telemetry, self._on_telemetry)
        bus.on(Setpoint, self._on_setpoint)
        bus.on(MotorCommandSent, self._on_motor)
        bus.on(MotorCommandSent, self._publish, interval_s=1.0 / RATE_HZ)

    def _on_telemetry(self, tm: Telemetry) -> None:
        self._vbat = tm.vbat_v

    def _on_setpoint(self, sp: Setpoint) -> None:
        self._duty_cap = sp.duty_cap

    def _on_motor(self, m: MotorCommandSent) -> None:
        self.monitor.update(m.t_ns / 1e9, self._vbat, np.asarray(m.pwm, dtype=float), self._duty_cap)

    def _publish(self, m: MotorCommandSent) -> None:
        self.bus.publish(self.monitor.message(m.t_ns))
