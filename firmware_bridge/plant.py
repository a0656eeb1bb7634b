"""The simulated BEAVIS: N vehicles stepped together, Eq. 1 with the CFD's vertical behaviour.

Geometry. The motors sit in an X (adjacent arms 90 deg apart) with props facing out, so motor i
pushes along a diagonal: M1 (-x,-y), M2 (-x,+y), M3 (+x,+y), M4 (+x,-y), each with its full thrust
T (Eq. 1 adds T to both x and y, i.e. sqrt(2) T; we keep the directions and normalise). Two motors
of one side (M3 + M4) push sqrt(2) T along an axis, one motor T along a diagonal: axis speed is the
fastest in the plane, diagonal speed 1/sqrt(2) of it. The paper's reverse ratio (2.45 diagonal,
1.5 axis) fits no geometry with symmetric drag, so we match its headline, 2.45 m/s as the fastest
in-plane speed, and print the axis and diagonal speeds beside the paper's in `campaign speed`.

Vertical. Eq. 1's Cz (q1 q2 - (q1 - q2)^2) is kept wherever the paper's controller uses it
(M1 = M3, M2 = M4), but it lifts with two adjacent motors where the CFD sinks. The plant uses

    V = 12 sqrt(M1 M2 M3 M4) - 4 (M1 M3 + M2 M4) - c_adj (q1 q2 - 4 sqrt(M1 M2 M3 M4))

which equals Eq. 1 whenever M1 = M3 and M2 = M4, and gives: all four up (4 T^2), an opposite
pair down (-4 T^2), an adjacent pair weakly down (-c_adj T^2), one motor nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_bridge.battery import LipoCell
from firmware_bridge.motors import Motors
from firmware_bridge.params import PlantParams
from firmware_bridge.sensors import Sensors
from firmware_bridge.terrain import Terrain
from firmware_bridge.wind import Wind, WindConfig
from protocols.telemetry import SensorSample

_S = 1.0 / np.sqrt(2.0)
# Body-frame push direction of M1..M4.
MOTOR_DIRECTIONS = np.array([[-_S, -_S], [-_S, _S], [_S, _S], [_S, -_S]])
# Yaw torque sign of M1..M4: q1 = M1 + M3 turns positive, q2 = M2 + M4 negative (Eq. 1).
MOTOR_YAW_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


@dataclass
class FaultPlan:
    """Per vehicle: which motor (0..3, -1 none) keeps what fraction of its thrust from when."""

    motor: np.ndarray
    t_s: np.ndarray
    health: np.ndarray

    @classmethod
    def none(cls, n: int) -> FaultPlan:
        return cls(np.full(n, -1), np.full(n, np.inf), np.ones(n))


class Plant:
    """State and physics of N vehicles; `step` takes u16 PWM (N, 4) and returns the sensor sample."""

    def __init__(
        self,
        n: int,
        p: PlantParams | None = None,
        *,
        seed: int = 0,
        wind: WindConfig | None = None,
        terrain: Terrain | None = None,
        start_pos: np.ndarray | None = None,
        start_yaw: np.ndarray | float = 0.0,
        soc: float | np.ndarray = 1.0,
        faults: FaultPlan | None = None,
    ) -> None:
        self.n = n
        self.p = p or PlantParams()
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self.pos = np.zeros((n, 3)) if start_pos is None else np.array(np.broadcast_to(start_pos, (n, 3)), dtype=float)
        self.vel = np.zeros((n, 3))
        self.accel = np.zeros((n, 3))
        self.psi = np.broadcast_to(np.asarray(start_yaw, dtype=float), (n,)).copy()
        self.wz = np.zeros(n)
        self.cos_psi, self.sin_psi = np.cos(self.psi), np.sin(self.psi)
        self.motors = Motors(self.p, n)
        self.battery = LipoCell(self.p, n, soc)
        self.wind = Wind(wind or WindConfig(), n, self.rng)
        self.terrain = terrain or Terrain()
        self.floor_m = self.terrain.height(self.pos[:, 0], self.pos[:, 1], 0.0)
        self.pos[:, 2] = np.maximum(self.pos[:, 2], self.floor_m)
        self.faults = faults or FaultPlan.none(n)
        self._fault_pending = self.faults.motor >= 0
        self.external_yaw_accel = np.zeros(n)  # spin disturbances (rad/s^2), set by the caller
        self.touchdown_speed_mps = np.zeros(n)  # fastest vertical speed at any ground contact
        self.on_ground = self.pos[:, 2] <= self.floor_m
        self.radio_active = np.ones(n, dtype=bool)  # 100 Hz telemetry (else 1 Hz, radio current negligible)
        self.sensors = Sensors(self.p, n, self.rng)
        p = self.p
        self._m = p.effective_mass_kg
        self._cd = p.drag_per_s
        self._cdz = p.drag_per_s * p.vertical_drag_ratio
        self._cz = p.cz
        self._cpsi = p.cpsi
        self._dpsi = p.yaw_drag_per_s

    def vertical_drive(self, m: np.ndarray) -> np.ndarray:
        """The CFD-consistent vertical term V(M1..M4) in N^2 (see the module docstring)."""
        m1, m2, m3, m4 = m[:, 0], m[:, 1], m[:, 2], m[:, 3]
        root = np.sqrt(m1 * m2 * m3 * m4)
        q1q2 = (m1 + m3) * (m2 + m4)
        return 12.0 * root - 4.0 * (m1 * m3 + m2 * m4) - self.p.adjacent_sink_ratio * (q1q2 - 4.0 * root)

    def _apply_faults(self) -> None:
        due = self._fault_pending & (self.t >= self.faults.t_s)
        if due.any():
            idx = np.flatnonzero(due)
            self.motors.health[idx, self.faults.motor[idx]] = self.faults.health[idx]
            self._fault_pending &= ~due

    def step(self, pwm: np.ndarray, dt: float) -> SensorSample:
        """Advance every vehicle by dt under the given motor PWM; return what the sensors read."""
        self.t += dt
        self.wind.step(self.t)
        if self._fault_pending.any():
            self._apply_faults()
        self.motors.step(pwm, dt)
        thrust = self.motors.thrust_n
        c, s = self.cos_psi, self.sin_psi

        fb = thrust @ MOTOR_DIRECTIONS  # body-frame push, N
        rel = self.vel - self.wind.velocity
        a = self.accel
        a[:, 0] = (c * fb[:, 0] - s * fb[:, 1]) / self._m - self._cd * rel[:, 0]
        a[:, 1] = (s * fb[:, 0] + c * fb[:, 1]) / self._m - self._cd * rel[:, 1]
        a[:, 2] = self._cz * self.vertical_drive(thrust) - self.p.net_accel_mps2 - self._cdz * rel[:, 2]
        yaw_acc = (self._cpsi * (thrust @ MOTOR_YAW_SIGN) - self._dpsi * self.wz + self.wind.yaw_accel
                   + self.external_yaw_accel)
        # Friction holds a vehicle the net force presses onto the floor: it does not slide (the
        # clamp below alone would still let it creep by a dt^2 each step).
        resting = self.on_ground & (a[:, 2] <= 0.0)
        if resting.any():
            a[resting, :2] = 0.0
            self.vel[resting, :2] = 0.0

        self.vel += a * dt
        self.pos += self.vel * dt
        self.wz += yaw_acc * dt
        self.psi += self.wz * dt
        self.cos_psi, self.sin_psi = np.cos(self.psi), np.sin(self.psi)

        # Ground contact: the floor (or a box) stops the fall and friction stops the slide.
        if self.terrain.boxes:
            self.floor_m = self.terrain.height(self.pos[:, 0], self.pos[:, 1], self.t)
        below = self.pos[:, 2] <= self.floor_m
        if below.any():
            self.touchdown_speed_mps = np.where(
                below & ~self.on_ground, np.maximum(self.touchdown_speed_mps, -self.vel[:, 2]), self.touchdown_speed_mps
            )
            self.pos[:, 2] = np.where(below, self.floor_m, self.pos[:, 2])
            self.vel[below] = np.where(self.vel[below] > 0, self.vel[below], 0.0) * np.array([0.0, 0.0, 1.0])
            a[below] = 0.0
            self.wz[below] *= 0.9
        self.on_ground = below

        i_m = self.motors.current_a  # summed column by column: a reduction over rows of four costs ten times as much
        current = (
            i_m[:, 0]
            + i_m[:, 1]
            + i_m[:, 2]
            + i_m[:, 3]
            + self.p.electronics_current_a
            + self.p.radio_current_a * self.radio_active
        )
        self.battery.step(current, dt)
        return self.sensors.read(self, dt)

    @property
    def yaw_rate_dps(self) -> np.ndarray:
        return np.degrees(self.wz)
