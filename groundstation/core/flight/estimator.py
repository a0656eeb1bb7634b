"""State estimator: raw gyro, accelerometer, ToF and flow -> position, velocity, yaw and yaw rate.

Height is kept twice: `z`, above the floor where the flight started, and `sep`, the separation above
whatever is under the vehicle now. A ToF step that lasts (a table, a roof, the paper's acrylic
sheet) moves the terrain estimate and leaves `z` alone; a spike that does not last is ignored.
Horizontal position is flow odometry (no absolute reference), heading is integrated gyro.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocols.telemetry import TOF_MAX_M, SensorSample

G = 9.80665


@dataclass(frozen=True)
class EstimatorConfig:
    dt: float = 0.01
    height_poles_per_s: float = 4.0  # observer poles of (z, vz, accel bias)
    tof_gate_m: float = 0.10  # innovations beyond this are a spike or a terrain step
    tof_step_confirm: int = 6  # consecutive consistent out-of-gate samples that make a step
    tof_step_tolerance_m: float = 0.06
    flow_blend: float = 0.08  # per step, pull of the flow velocity on the inertial one
    flow_npix: float = 30.0  # PMW3901 as in the Crazyflie firmware (mm_flow.c)
    flow_thetapix_rad: float = float(np.radians(4.2))
    flow_counts_per_px: float = 10.0
    flow_min_squal: float = 20.0
    no_flow_decay: float = 0.02  # per step
    rest_tau_s: float = 0.5  # averaging time of the bias calibration at rest


@dataclass
class State:
    """Estimated state of N vehicles (SI units, earth frame unless named _b)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    yaw: np.ndarray
    wz: np.ndarray
    sep: np.ndarray  # separation above what is below
    terrain: np.ndarray  # height of what is below, relative to the take-off floor
    ax_b: np.ndarray  # measured body specific force, bias removed
    ay_b: np.ndarray
    az: np.ndarray  # measured vertical acceleration
    tof_ok: np.ndarray
    cos_yaw: np.ndarray
    sin_yaw: np.ndarray


class Estimator:
    """Estimator for N vehicles; `update` takes one SensorSample and returns the State."""

    def __init__(self, n: int, cfg: EstimatorConfig | None = None) -> None:
        self.cfg = cfg or EstimatorConfig()
        self.n = n
        z = np.zeros
        self.s = State(z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n),
                       np.zeros(n, bool), np.ones(n), z(n))
        self.acc_bias_z = z(n)  # in m/s^2, observer state
        self.gyro_bias_dps = z(n)
        self.acc_bias_xy_g = z((n, 2))
        self.acc_bias_z_g = z(n)
        self._rest_time = z(n)
        self._step_count = z(n)
        self._tof_seen = np.zeros(n, dtype=bool)
        self._step_value = z(n)
        self._flow_scale = self.cfg.flow_thetapix_rad / (self.cfg.flow_counts_per_px * self.cfg.flow_npix * self.cfg.dt)
        p = self.cfg.height_poles_per_s
        dt = self.cfg.dt
        self._l = (3 * p * dt, 3 * p * p * dt, p**3 * dt)

    def update(self, m: SensorSample, at_rest: np.ndarray) -> State:
        """Fuse one sample. `at_rest` marks vehicles known to sit still (disarmed on the floor):
        their gyro and accelerometer biases are re-learnt and their motion is held at zero."""
        s, dt = self.s, self.cfg.dt
        self._learn_biases(m, at_rest)

        # Heading: integrated gyro.
        s.wz = np.radians(m.gyro_z_dps - self.gyro_bias_dps)
        s.yaw = s.yaw + s.wz * dt
        c, sn = np.cos(s.yaw), np.sin(s.yaw)
        s.cos_yaw, s.sin_yaw = c, sn

        # Accelerations in SI, biases removed.
        s.ax_b = (m.acc_x_g - self.acc_bias_xy_g[:, 0]) * G
        s.ay_b = (m.acc_y_g - self.acc_bias_xy_g[:, 1]) * G
        s.az = (m.acc_z_g - 1.0 - self.acc_bias_z_g) * G

        self._height(m)
        self._horizontal(m, at_rest)
        return s

    def _learn_biases(self, m: SensorSample, at_rest: np.ndarray) -> None:
        """Vehicles at rest re-learn their gyro and accelerometer biases (a running mean over rest_tau_s)."""
        cfg, dt = self.cfg, self.cfg.dt
        if at_rest.any():
            self._rest_time = np.where(at_rest, self._rest_time + dt, 0.0)
            w = np.where(at_rest, dt / np.minimum(self._rest_time + dt, cfg.rest_tau_s), 0.0)
            self.gyro_bias_dps += w * (m.gyro_z_dps - self.gyro_bias_dps)
            self.acc_bias_xy_g[:, 0] += w * (m.acc_x_g - self.acc_bias_xy_g[:, 0])
            self.acc_bias_xy_g[:, 1] += w * (m.acc_y_g - self.acc_bias_xy_g[:, 1])
            self.acc_bias_z_g += w * (m.acc_z_g - 1.0 - self.acc_bias_z_g)
        else:
            self._rest_time[:] = 0.0

    def _height(self, m: SensorSample) -> None:
        """Predict with the accelerometer, correct with the ToF unless it spikes or steps."""
        cfg, s, dt = self.cfg, self.s, self.cfg.dt
        s.z = s.z + s.vz * dt
        s.vz = s.vz + (s.az - self.acc_bias_z) * dt
        tof_m = m.zrange_mm * 0.001
        valid = tof_m < TOF_MAX_M
        first = valid & ~self._tof_seen
        if first.any():  # the first reading sets the height (the vehicle may already be up)
            s.z = np.where(first, tof_m + s.terrain, s.z)
            self._tof_seen |= valid
        innov = tof_m - (s.z - s.terrain)
        inside = valid & (np.abs(innov) < cfg.tof_gate_m)
        outside = valid & ~inside
        consistent = outside & (np.abs(innov - self._step_value) < cfg.tof_step_tolerance_m)
        self._step_count = np.where(consistent, self._step_count + 1, np.where(outside, 1.0, 0.0))
        self._step_value = np.where(outside & ~consistent, innov, self._step_value)
        step = self._step_count >= cfg.tof_step_confirm
        if step.any():  # a lasting step: what is below changed, the vehicle did not move
            s.terrain = s.terrain - np.where(step, self._step_value, 0.0)
            self._step_count = np.where(step, 0.0, self._step_count)
        e = np.where(inside, innov, 0.0)
        l1, l2, l3 = self._l
        s.z = s.z + l1 * e
        s.vz = s.vz + l2 * e
        self.acc_bias_z = self.acc_bias_z - l3 * e
        s.sep = s.z - s.terrain
        s.tof_ok = valid

    def _horizontal(self, m: SensorSample, at_rest: np.ndarray) -> None:
        """Inertial velocity pulled towards the flow velocity, integrated to position."""
        cfg, s, dt = self.cfg, self.s, self.cfg.dt
        c, sn = s.cos_yaw, s.sin_yaw
        ax_e = c * s.ax_b - sn * s.ay_b
        ay_e = sn * s.ax_b + c * s.ay_b
        s.vx = s.vx + ax_e * dt
        s.vy = s.vy + ay_e * dt
        h = np.maximum(s.sep, 0.1) * self._flow_scale
        fvx_b, fvy_b = m.flow_dx * h, m.flow_dy * h
        fvx, fvy = c * fvx_b - sn * fvy_b, sn * fvx_b + c * fvy_b
        # Without a usable flow image (too low, too high) the velocity relaxes to zero: inertial
        # dead reckoning alone would run away.
        flow_ok = m.flow_squal >= cfg.flow_min_squal
        k = np.where(flow_ok, cfg.flow_blend, cfg.no_flow_decay)
        s.vx = s.vx + k * (np.where(flow_ok, fvx, 0.0) - s.vx)
        s.vy = s.vy + k * (np.where(flow_ok, fvy, 0.0) - s.vy)
        if at_rest.any():
            s.vx = np.where(at_rest, 0.0, s.vx)
            s.vy = np.where(at_rest, 0.0, s.vy)
            s.vz = np.where(at_rest, 0.0, s.vz)
        s.x = s.x + s.vx * dt
        s.y = s.y + s.vy * dt
