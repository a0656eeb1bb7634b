"""The 1S LiPo: open-circuit voltage against charge, internal-resistance sag, coulomb counting."""

from __future__ import annotations

import numpy as np
from numba import njit

from firmware_bridge.params import PlantParams

# Open-circuit voltage of a 1S LiPo at rest against state of charge (typical cell, assumption).
SOC_POINTS = np.array([0.00, 0.03, 0.06, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.00])
OCV_POINTS_V = np.array([3.00, 3.30, 3.53, 3.65, 3.72, 3.76, 3.79, 3.82, 3.86, 3.92, 3.98, 4.07, 4.20])


def open_circuit_voltage(soc: np.ndarray) -> np.ndarray:
    """Resting cell voltage for a state of charge in 0..1."""
    return np.interp(soc, SOC_POINTS, OCV_POINTS_V)


@njit(cache=True)
def _ocv(soc: float) -> float:
    """`open_circuit_voltage` of one cell, compiled: numpy's interpolation (the same formula, the
    same segment) without the 0.1 us that `np.interp` spends checking its table at every call."""
    if soc <= SOC_POINTS[0]:
        return OCV_POINTS_V[0]
    if soc >= SOC_POINTS[-1]:
        return OCV_POINTS_V[-1]
    j = 0
    while SOC_POINTS[j + 1] <= soc:
        j += 1
    slope = (OCV_POINTS_V[j + 1] - OCV_POINTS_V[j]) / (SOC_POINTS[j + 1] - SOC_POINTS[j])
    return slope * (soc - SOC_POINTS[j]) + OCV_POINTS_V[j]


@njit(cache=True)
def cell_step(current_a: np.ndarray, dt: float, capacity_ah: float, resistance_ohm: float, soc: np.ndarray,
              used_ah: np.ndarray, voltage_v: np.ndarray, drawn_a: np.ndarray) -> None:
    """Draw each cell's current for dt seconds: charge counted, voltage sagged (in place)."""
    for i in range(soc.size):
        drawn_a[i] = current_a[i]
        dq = current_a[i] * (dt / 3600.0)
        used_ah[i] += dq
        soc[i] = max(soc[i] - dq / capacity_ah, 0.0)
        voltage_v[i] = _ocv(soc[i]) - current_a[i] * resistance_ohm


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
        cell_step(np.asarray(current_a, dtype=float), dt, self.p.battery_capacity_ah, self.p.battery_resistance_ohm,
                  self.soc, self.used_ah, self.voltage_v, self.current_a)
