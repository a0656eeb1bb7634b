"""The motors' duty cycle: per motor, the share of ticks it ran and its mean PWM over the last
1 s and 10 s, and the bus component that publishes it as `/flight/duty_cycle` once a second."""

from __future__ import annotations

import numpy as np

from groundstation.core.bus import Bus
from protocols.messages import DutyCycle, MotorCommandSent

RATE_HZ = 1.0
Quad = tuple[float, float, float, float]  # one value per motor, M1..M4


def _quad(v: np.ndarray) -> Quad:
    return float(v[0]), float(v[1]), float(v[2]), float(v[3])


class DutyCycleMeter:
    """Per motor: share of ticks on and mean PWM over the last 1 s and 10 s (100 Hz ticks)."""

    def __init__(self, rate_hz: float = 100.0) -> None:
        self.rate = int(rate_hz)
        self._pwm = np.zeros((10 * self.rate, 4))
        self._n = 0

    def add(self, pwm: np.ndarray) -> None:
        self._pwm[self._n % len(self._pwm)] = pwm
        self._n += 1

    def message(self, t_ns: int) -> DutyCycle:
        def window(ticks: int) -> tuple[Quad, Quad]:
            k = min(ticks, self._n)
            if k == 0:
                return (0.0,) * 4, (0.0,) * 4
            idx = (self._n - 1 - np.arange(k)) % len(self._pwm)
            w = self._pwm[idx]
            on, mean = (w > 0).mean(axis=0), w.mean(axis=0)
            return _quad(np.round(on, 3)), _quad(np.round(mean, 1))

        on1, mean1 = window(self.rate)
        on10, mean10 = window(10 * self.rate)
        return DutyCycle(t_ns=t_ns, on_fraction_1s=on1, on_fraction_10s=on10, mean_pwm_1s=mean1, mean_pwm_10s=mean10)


class DutyMeter:
    """On the bus: every motor command sent into the windows, published once a second."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.meter = DutyCycleMeter()
        bus.on(MotorCommandSent, lambda m: self.meter.add(np.asarray(m.pwm, dtype=float)))
        bus.on(MotorCommandSent, lambda m: bus.publish(self.meter.message(m.t_ns)), interval_s=1.0 / RATE_HZ)
