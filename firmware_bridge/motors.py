"""The four coreless motors: u16 PWM -> RPM (first-order lag) -> thrust and battery current."""

from __future__ import annotations

import numpy as np

from firmware_bridge.params import PlantParams
from protocols.telemetry import PWM_MAX


class Motors:
    """Motor speeds of N vehicles; `health` scales each motor's thrust (0 = stopped, 0.5 = half lost)."""

    def __init__(self, p: PlantParams, n: int) -> None:
        self.p = p
        self.rpm = np.zeros((n, 4))
        self.health = np.ones((n, 4))
        self.thrust_n = np.zeros((n, 4))
        self.current_a = np.zeros((n, 4))

    def step(self, pwm: np.ndarray, dt: float) -> None:
        """Advance the motor speeds towards the commanded PWM and update thrust and current."""
        p = self.p
        target = (p.rpm_max / PWM_MAX) * np.minimum(np.maximum(pwm, 0), PWM_MAX) * (self.health > 0.0)
        self.rpm += (target - self.rpm) * (1.0 - np.exp(-dt / p.motor_tau_s))
        frac = self.rpm * (1.0 / p.rpm_max)
        f2 = frac * frac
        self.thrust_n = (p.thrust_max_n * self.health) * f2
        self.current_a = p.motor_current_full_a * f2 * frac
