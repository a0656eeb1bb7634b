"""The ground station's nominal model of BEAVIS: the paper's Eq. 1 with identified coefficients.

This is all the flight core knows about the vehicle. Its coefficients come from the calibration
described in docs/MODEL.md, rounded as an identification would give them; it does not know the
vehicle's trim or its gusts, and its coefficients are off by a few per cent. Feedback makes up the
difference.

Vertically it corrects Eq. 1 with the paper's own CFD (Sec. 4): Eq. 1's Cz (q1 q2 - (q1 - q2)^2) is
kept exactly where STEP 1 uses it (M1 = M3, M2 = M4), but two adjacent motors sink weakly instead
of lifting. Without that correction the mixer believes every lateral push lifts, and near neutral
buoyancy it has almost no lateral authority (about 0.3 m/s^2: blown away by a 1 m/s breeze).

Body frame, motor numbering and signs follow Eq. 1: q1 = M1 + M3 turns +yaw, q2 = M2 + M4 turns -yaw,
M1 pushes (-x,-y), M2 (-x,+y), M3 (+x,+y), M4 (+x,-y).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import cached_property
from typing import NamedTuple, TypeVar

import numpy as np
from numba import njit

from protocols.telemetry import PWM_MAX

SQRT2 = float(np.sqrt(2.0))
AngleT = TypeVar("AngleT", float, np.ndarray)
MOTOR_DIRECTIONS = np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, -1.0]]) / SQRT2
MOTOR_YAW_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


def wrap(a: AngleT) -> AngleT:
    """Angle to [-pi, pi) (elementwise; a plain float gives a numpy float)."""
    return np.remainder(a + np.pi, 2.0 * np.pi) - np.pi


@njit(cache=True)
def wrap1(a: float) -> float:
    """`wrap` of one angle, for the compiled kernels."""
    return np.remainder(a + np.pi, 2.0 * np.pi) - np.pi


class ModelPack(NamedTuple):
    """`NominalModel`'s coefficients as the compiled kernels take them (numba reads a NamedTuple's
    fields as constants of the call, not a dataclass)."""

    thrust_max_n: float
    mass_kg: float
    drag_per_s: float
    vertical_drag_ratio: float
    cz: float
    cpsi: float
    yaw_drag_per_s: float
    adjacent_sink_ratio: float
    motor_tau_s: float
    k_lat: float


@njit(cache=True)
def forward1(mp: ModelPack, m1: float, m2: float, m3: float, m4: float) -> tuple[float, float, float, float]:
    """F for one vehicle's thrusts: body (a_x, a_y), a_z and tau_z, drag excluded (`NominalModel.forward`)."""
    q1, q2 = m1 + m3, m2 + m4
    root = np.sqrt(max(m1 * m2 * m3 * m4, 0.0))
    v = 12.0 * root - 4.0 * (m1 * m3 + m2 * m4) - mp.adjacent_sink_ratio * (q1 * q2 - 4.0 * root)
    k = mp.k_lat
    return k * (m3 + m4 - m1 - m2), k * (m3 + m2 - m1 - m4), mp.cz * v, mp.cpsi * (q1 - q2)


@njit(cache=True)
def _forward_batch(mp: ModelPack, m1: np.ndarray, m2: np.ndarray, m3: np.ndarray, m4: np.ndarray) -> np.ndarray:
    out = np.empty((4, m1.size))
    for i in range(m1.size):
        out[0, i], out[1, i], out[2, i], out[3, i] = forward1(mp, m1[i], m2[i], m3[i], m4[i])
    return out


@njit(cache=True)
def vertical_split1(c_adj: float, q1: float, q2: float, s1_sq: float, s2_sq: float) -> tuple[float, float]:
    """a_z / Cz for pair sums q1, q2 split by M3 - M1 = s1, M4 - M2 = s2 (given squared: the
    mixer's Newton steps hold them), and its derivative along q2 with q1 - q2 held (the yaw torque
    kept)."""
    r1 = np.sqrt(max(q1 * q1 - s1_sq, 1e-10))
    r2 = np.sqrt(max(q2 * q2 - s2_sq, 1e-10))
    c3 = 3.0 + c_adj
    r12 = r1 * r2
    v = c3 * r12 - r1 * r1 - r2 * r2 - c_adj * q1 * q2
    dv = c3 * (q1 * r2 / r1 + q2 * r1 / r2) - (2.0 + c_adj) * (q1 + q2)
    return v, dv


@njit(cache=True)
def f1_inverse_q2(mp: ModelPack, az: float, tau: float) -> float:
    """F1^-1's q2 for one vehicle (`NominalModel.f1_inverse`; q1 is q2 + tau / Cpsi, floored at 0)."""
    d = tau / mp.cpsi
    a = max(az / mp.cz, -d * d)
    q2 = 0.5 * (-d + np.sqrt(max(5.0 * d * d + 4.0 * a, 0.0)))
    return max(q2, 0.0)


@njit(cache=True)
def _f1_inverse_batch(mp: ModelPack, az: np.ndarray, tau: np.ndarray) -> np.ndarray:
    return np.array([f1_inverse_q2(mp, az[i], tau[i]) for i in range(az.size)])


@njit(cache=True)
def pwm_from_thrust1(thrust_max_n: float, m: float) -> float:
    """u16 PWM for one motor's thrust (thrust ~ RPM^2, RPM ~ PWM)."""
    return np.rint(np.sqrt(min(max(m / thrust_max_n, 0.0), 1.0)) * PWM_MAX)


@dataclass(frozen=True)
class NominalModel:
    """Eq. 1 coefficients in SI units."""

    thrust_max_n: float = 0.154  # 15.7 gf
    mass_kg: float = 0.22  # vehicle + helium + entrained air
    drag_per_s: float = 0.40  # Cd
    vertical_drag_ratio: float = 1.0  # r
    cz: float = 12.5  # m/s^2 per N^2
    cpsi: float = 5.6  # rad/s^2 per N of q1 - q2
    yaw_drag_per_s: float = 0.29  # the yaw damping Eq. 1 lacks
    adjacent_sink_ratio: float = 0.4  # CFD: an adjacent pair sinks weakly (in units of Cz M^2)
    motor_tau_s: float = 0.03

    @property
    def k_lat(self) -> float:
        """Eq. 1's 1/m with the X mounting's 1/sqrt(2): body acceleration per N of (M3 + M4 - M1 - M2)."""
        return 1.0 / (SQRT2 * self.mass_kg)

    @cached_property
    def packed(self) -> ModelPack:
        """The coefficients for the compiled kernels."""
        return ModelPack(**asdict(self), k_lat=self.k_lat)

    @property
    def max_speed_mps(self) -> float:
        """Fastest steady speed: two motors at full thrust along a body axis against drag."""
        return 2.0 * self.thrust_max_n * self.k_lat / self.drag_per_s

    # --- Eq. 1 with the CFD vertical ------------------------------------------------------------
    def forward(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """F: motor thrusts (..., 4) -> body (a_x, a_y), a_z and yaw acceleration tau_z, drag
        excluded (`forward1` over the batch)."""
        m = np.asarray(m, dtype=float)
        rows = (np.ascontiguousarray(m[..., j]).ravel() for j in range(4))
        ax, ay, az, tau = (row.reshape(m.shape[:-1]) for row in _forward_batch(self.packed, *rows))
        return ax, ay, az, tau

    def f1(self, q1: np.ndarray, q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F1 (Eq. 1, STEP 1 with M1 = M3, M2 = M4): pair sums -> (a_z, tau_z)."""
        d = q1 - q2
        return self.cz * (q1 * q2 - d * d), self.cpsi * d

    def f1_inverse(self, az: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closed-form F1^-1: d = tau/Cpsi, then q2^2 + d q2 - (a_z/Cz + d^2) = 0, positive root.

        Where the request is infeasible (a_z < -Cz d^2: more descent than that yaw torque gives),
        it returns the nearest feasible pair, the one pair off and the other at |d|.
        """
        az, tau = (np.ascontiguousarray(x, dtype=float) for x in np.broadcast_arrays(az, tau))
        q2 = _f1_inverse_batch(self.packed, az.ravel(), tau.ravel()).reshape(az.shape)
        return np.maximum(q2 + tau / self.cpsi, 0.0), q2

    def f1_inverse_newton(self, az: np.ndarray, tau: np.ndarray, iterations: int = 30) -> tuple[np.ndarray, np.ndarray]:
        """F1^-1 by Newton-Raphson, as the paper does it; agrees with `f1_inverse` where feasible."""
        d0 = tau / self.cpsi
        q2 = np.sqrt(np.abs(az) / self.cz + d0 * d0) + np.abs(d0)
        q1 = q2 + d0
        for _ in range(iterations):
            g1 = self.cz * (q1 * q2 - (q1 - q2) ** 2) - az
            g2 = self.cpsi * (q1 - q2) - tau
            j11 = self.cz * (q2 - 2.0 * (q1 - q2))
            j12 = self.cz * (q1 + 2.0 * (q1 - q2))
            j21, j22 = self.cpsi, -self.cpsi
            det = j11 * j22 - j12 * j21
            det = np.where(np.abs(det) < 1e-12, 1e-12, det)
            q1 = q1 - (j22 * g1 - j12 * g2) / det
            q2 = q2 - (-j21 * g1 + j11 * g2) / det
        return q1, q2
