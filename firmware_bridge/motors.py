"""The four coreless motors: u16 PWM -> RPM (first-order lag) -> thrust and battery current."""

from __future__ import annotations

import numpy as np
from numba import njit

from firmware_bridge.params import PlantParams
from protocols.telemetry import PWM_MAX


@njit(cache=True)
def _step(pwm: np.ndarray, alpha: float, k_rpm: float, inv_rpm_max: float, thrust_max_n: float,
          current_full_a: float, health: np.ndarray, rpm: np.ndarray, thrust_n: np.ndarray,
          current_a: np.ndarray) -> None:
    for i in range(rpm.shape[0]):
        for j in range(4):
            running = 1.0 if health[i, j] > 0.0 else 0.0
            target = k_rpm * min(max(pwm[i, j], 0.0), PWM_MAX) * running
            rpm[i, j] += (target - rpm[i, j]) * alpha
            frac = rpm[i, j] * inv_rpm_max
            f2 = frac * frac
            thrust_n[i, j] = (thrust_max_n * health[i, j]) * f2
            current_a[i, j] = current_full_a * f2 * frac


class Motors:
    """Motor speeds of N vehicles; `health` scales each motor's thrust (0 = stopped, 0.5 = half lost).
    Its arrays are updated in place by a compiled step."""

    def __init__(self, p: PlantParams, n: int) -> None:
        self.p = p
        self.rpm = np.zeros((n, 4))
        self.health = np.ones((n, 4))
        self.thrust_n = np.zeros((n, 4))
        self.current_a = np.zeros((n, 4))

    def step(self, pwm: np.ndarray, dt: float) -> None:
        """Advance the motor speeds towards the commanded PWM and update thrust and current."""
        p = self.p
        _step(np.asarray(pwm, dtype=float), float(1.0 - np.exp(-dt / p.motor_tau_s)), p.rpm_max / PWM_MAX,
              1.0 / p.rpm_max, p.thrust_max_n, p.motor_current_full_a, self.health, self.rpm, self.thrust_n,
              self.current_a)
