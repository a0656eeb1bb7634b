"""The 1S LiPo: open-circuit voltage against charge, internal-resistance sag, coulomb counting."""

from __future__ import annotations

import numpy as np

from firmware_bridge.params import PlantParams

# Open-circuit voltage of a 1S LiPo at rest against state of charge (typical cell, assumption).
SOC_POINTS = np.array([0.00, 0.03, 0.06, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.00])
OCV_POINTS_V = np.array([3.00, 3.30, 3.53, 3.65, 3.72, 3.76, 3.79, 3.82, 3.86, 3.92, 3.98, 4.07, 4.20])


def open_circuit_voltage(soc: np.ndarray) -> np.ndarray:
    """Resting cell voltage for a state of charge in 0..1."""
    return np.interp(soc, SOC_POINTS, OCV_POINTS_V)


class LipoCell:
    """Charge and terminal voltage of N cells."""

    def __init__(self, p: PlantParams, n: int, soc: float | np.ndarray = 1.0) -> None:
        self.p = p
        self.soc = np.broadcast_to(np.asarray(soc, dtype=float), (n,)).copy()
        self.current_a = np.zeros(n)
        self.voltage_v = open_circuit_voltage(self.soc)
        self.used_ah = np.zeros(n)

    def step(self, current_a: np.ndarray, dt: float) -> None:
        """Draw the given current for dt seconds."""
        self.current_a = current_a
        dq = current_a * (dt / 3600.0)
        self.used_ah += dq
        self.soc = np.maximum(self.soc - dq / self.p.battery_capacity_ah, 0.0)
        self.voltage_v = open_circuit_voltage(self.soc) - current_a * self.p.battery_resistance_ohm
