"""The motors' duty cycle: per motor, the share of ticks it ran and its mean PWM over the last
1 s and 10 s, and the bus component that publishes it as `/flight/duty_cycle` once a second."""

from __future__ import annotations

import numpy as np

from groundstation.bus import Bus
from protocols.messages import DutyCycle, MotorCommandSent

RATE_HZ = 1.0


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
        def window(ticks: int) -> tuple[tuple, tuple]:
            k = min(ticks, self._n)
            if k == 0:
                return (0.0,) * 4, (0.0,) * 4
            idx = (self._n - 1 - np.arange(k)) % len(self._pwm)
            w = self._pwm[idx]
            return tuple(round(float(x), 3) for x in (w > 0).mean(axis=0)), tuple(
                round(float(x), 1) for x in w.mean(axis=0)
            )

        on1, mean1 = window(self.rate)
        on10, mean10 = window(10 * self.rate)
        return DutyCycle(t_ns, on1, on10, mean1, mean10)


class DutyMeter:
    """On the bus: every motor command sent into the windows, published once a second."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.meter = DutyCycleMeter()
        bus.on(MotorCommandSent.TOPIC, lambda m: self.meter.add(np.asarray(m.pwm, dtype=float)))
        bus.on(MotorCommandSent.TOPIC, lambda m: bus.publish(self.meter.message(m.t_ns)), interval_s=1.0 / RATE_HZ)
