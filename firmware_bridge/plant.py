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
from numba import njit

from firmware_bridge.battery import LipoCell, cell_step
from firmware_bridge.motors import Motors
from firmware_bridge.params import PlantParams
from firmware_bridge.sensors import Sensors
from firmware_bridge.terrain import Terrain, Terrains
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


@njit(cache=True)
def _vertical_drive1(c_adj: float, m1: float, m2: float, m3: float, m4: float) -> float:
    """The CFD-consistent vertical term V(M1..M4) in N^2 (see the module docstring)."""
    root = np.sqrt(m1 * m2 * m3 * m4)
    q1q2 = (m1 + m3) * (m2 + m4)
    return 12.0 * root - 4.0 * (m1 * m3 + m2 * m4) - c_adj * (q1q2 - 4.0 * root)


@njit(cache=True)
def _move(dt: float, mass: float, cd: float, cdz: float, cz: float, cpsi: float, dpsi: float, net_accel: float,
          c_adj: float, thrust: np.ndarray, wind_v: np.ndarray, wind_yaw: np.ndarray, external_yaw: np.ndarray,
          on_ground: np.ndarray, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray, psi: np.ndarray,
          wz: np.ndarray, cos_psi: np.ndarray, sin_psi: np.ndarray) -> None:
    """Forces to motion for every vehicle, before ground contact."""
    for i in range(psi.size):
        t1, t2, t3, t4 = thrust[i, 0], thrust[i, 1], thrust[i, 2], thrust[i, 3]
        fb0 = t1 * MOTOR_DIRECTIONS[0, 0] + t2 * MOTOR_DIRECTIONS[1, 0] + t3 * MOTOR_DIRECTIONS[2, 0] \
            + t4 * MOTOR_DIRECTIONS[3, 0]  # body-frame push, N
        fb1 = t1 * MOTOR_DIRECTIONS[0, 1] + t2 * MOTOR_DIRECTIONS[1, 1] + t3 * MOTOR_DIRECTIONS[2, 1] \
            + t4 * MOTOR_DIRECTIONS[3, 1]
        c, s = cos_psi[i], sin_psi[i]
        accel[i, 0] = (c * fb0 - s * fb1) / mass - cd * (vel[i, 0] - wind_v[i, 0])
        accel[i, 1] = (s * fb0 + c * fb1) / mass - cd * (vel[i, 1] - wind_v[i, 1])
        accel[i, 2] = cz * _vertical_drive1(c_adj, t1, t2, t3, t4) - net_accel - cdz * (vel[i, 2] - wind_v[i, 2])
        yaw_acc = (cpsi * (t1 * MOTOR_YAW_SIGN[0] + t2 * MOTOR_YAW_SIGN[1] + t3 * MOTOR_YAW_SIGN[2]
                           + t4 * MOTOR_YAW_SIGN[3]) - dpsi * wz[i] + wind_yaw[i] + external_yaw[i])
        # Friction holds a vehicle the net force presses onto the floor: it does not slide (the
        # clamp below alone would still let it creep by a dt^2 each step).
        if on_ground[i] and accel[i, 2] <= 0.0:
            accel[i, 0], accel[i, 1] = 0.0, 0.0
            vel[i, 0], vel[i, 1] = 0.0, 0.0
        for k in range(3):
            vel[i, k] += accel[i, k] * dt
            pos[i, k] += vel[i, k] * dt
        wz[i] += yaw_acc * dt
        psi[i] += wz[i] * dt
        cos_psi[i], sin_psi[i] = np.cos(psi[i]), np.sin(psi[i])


@njit(cache=True)
def _land(floor_m: np.ndarray, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray, wz: np.ndarray,
          on_ground: np.ndarray, touchdown_mps: np.ndarray, motor_a: np.ndarray, base_a: float, radio_a: float,
          radio_active: np.ndarray, current_a: np.ndarray) -> None:
    """Ground contact (the floor, or a box, stops the fall and friction the slide), and the current
    every vehicle draws."""
    for i in range(wz.size):
        below = pos[i, 2] <= floor_m[i]
        if below:
            if not on_ground[i]:
                touchdown_mps[i] = max(touchdown_mps[i], -vel[i, 2])
            pos[i, 2] = floor_m[i]
            vel[i, 0], vel[i, 1], vel[i, 2] = 0.0, 0.0, max(vel[i, 2], 0.0)
            accel[i, 0], accel[i, 1], accel[i, 2] = 0.0, 0.0, 0.0
            wz[i] *= 0.9
        on_ground[i] = below
        current_a[i] = (motor_a[i, 0] + motor_a[i, 1] + motor_a[i, 2] + motor_a[i, 3] + base_a
                        + radio_a * (1.0 if radio_active[i] else 0.0))


class Plant:
    """State and physics of N vehicles; `step` takes u16 PWM (N, 4) and returns the sensor sample."""

    def __init__(
        self,
        n: int,
        p: PlantParams | None = None,
        *,
        seed: int = 0,
        wind: WindConfig | None = None,
        terrain: Terrain | Terrains | None = None,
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
        if isinstance(terrain, Terrains) and len(terrain.per_vehicle) != n:
            raise ValueError(f"{len(terrain.per_vehicle)} terrains for {n} vehicles")
        self.terrain: Terrain | Terrains = terrain or Terrain()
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
        self._current = np.zeros(n)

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
        w = self.wind
        _move(dt, self._m, self._cd, self._cdz, self._cz, self._cpsi, self._dpsi, self.p.net_accel_mps2,
              self.p.adjacent_sink_ratio, self.motors.thrust_n, w.velocity, np.broadcast_to(w.yaw_accel, (self.n,)),
              self.external_yaw_accel, self.on_ground, self.pos, self.vel, self.accel, self.psi, self.wz,
              self.cos_psi, self.sin_psi)
        if self.terrain.boxes:
            self.floor_m = self.terrain.height(self.pos[:, 0], self.pos[:, 1], self.t)
        current = self._current
        _land(self.floor_m, self.pos, self.vel, self.accel, self.wz, self.on_ground, self.touchdown_speed_mps,
              self.motors.current_a, self.p.electronics_current_a, self.p.radio_current_a, self.radio_active, current)
        b = self.battery
        cell_step(current, dt, self.p.battery_capacity_ah, self.p.battery_resistance_ohm, b.soc, b.used_ah,
                  b.voltage_v, b.current_a)
        return self.sensors.read(self, dt)

    @property
    def yaw_rate_dps(self) -> np.ndarray:
        return np.degrees(self.wz)
