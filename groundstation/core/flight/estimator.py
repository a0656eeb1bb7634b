"""State estimator: raw gyro, accelerometer, ToF and flow -> position, velocity, yaw and yaw rate.

Height is kept twice: `z`, above the floor where the flight started, and `sep`, the separation above
whatever is under the vehicle now. A ToF step that lasts (a table, a roof, the paper's acrylic
sheet) moves the terrain estimate and leaves `z` alone; a spike that does not last is ignored.
Horizontal position is flow odometry (no absolute reference), heading is integrated gyro. Its update
is one compiled loop over the vehicles (`_update`), and the State's arrays are updated in place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from protocols.telemetry import TOF_MAX_M, SensorSample

G = 9.80665


class EstimatorConfig(NamedTuple):
    """The estimator's tuning (a NamedTuple: the compiled update reads it as it is)."""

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
    rest_tau_s: float = 15.0  # at rest, the biases are the mean of up to the last this long (1 s leaves 0.01 deg/s)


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


# The per-vehicle stages take and give scalars, never arrays: an array handed to a compiled
# function costs two atomic reference-count operations, more than the stage's arithmetic.
@njit(cache=True)
def _height(cfg: EstimatorConfig, tof_m: float, l1: float, l2: float, l3: float, z: float, vz: float, az: float,
            terrain: float, bias: float, count: float, seen: bool, value: float) -> tuple[
        float, float, float, float, float, bool, float, bool]:
    """Predict with the accelerometer, correct with the ToF unless it spikes or steps; (z, vz,
    terrain, accelerometer bias, step count, ToF seen, step value, ToF valid)."""
    dt = cfg.dt
    z = z + vz * dt
    vz = vz + (az - bias) * dt
    valid = tof_m < TOF_MAX_M
    if valid and not seen:  # the first reading sets the height (the vehicle may already be up)
        z = tof_m + terrain
        seen = True
    innov = tof_m - (z - terrain)
    inside = valid and abs(innov) < cfg.tof_gate_m
    outside = valid and not inside
    consistent = outside and abs(innov - value) < cfg.tof_step_tolerance_m
    count = count + 1 if consistent else (1.0 if outside else 0.0)
    if outside and not consistent:
        value = innov
    if count >= cfg.tof_step_confirm:  # a lasting step: what is below changed, the vehicle did not move
        terrain = terrain - value
        count = 0.0
    e = innov if inside else 0.0
    return z + l1 * e, vz + l2 * e, terrain, bias - l3 * e, count, seen, value, valid


@njit(cache=True)
def _horizontal(cfg: EstimatorConfig, flow_scale: float, flow_dx: float, flow_dy: float, flow_squal: float,
                c: float, sn: float, ax_b: float, ay_b: float, height_m: float, vx: float,
                vy: float) -> tuple[float, float]:
    """Inertial velocity pulled towards the flow velocity, the flow scaled by `height_m` (what the
    flow sensor sees is that far below); (vx, vy)."""
    dt = cfg.dt
    vx = vx + (c * ax_b - sn * ay_b) * dt
    vy = vy + (sn * ax_b + c * ay_b) * dt
    h = max(height_m, 0.1) * flow_scale
    fvx_b, fvy_b = flow_dx * h, flow_dy * h
    # Without a usable flow image (too low, too high) the velocity relaxes to zero: inertial
    # dead reckoning alone would run away.
    if flow_squal >= cfg.flow_min_squal:
        return (vx + cfg.flow_blend * (c * fvx_b - sn * fvy_b - vx),
                vy + cfg.flow_blend * (sn * fvx_b + c * fvy_b - vy))
    return vx + cfg.no_flow_decay * (0.0 - vx), vy + cfg.no_flow_decay * (0.0 - vy)


@njit(cache=True)
def _update(cfg: EstimatorConfig, flow_scale: float, l1: float, l2: float, l3: float, at_rest: np.ndarray,
            gyro_z_dps: np.ndarray, acc_x_g: np.ndarray, acc_y_g: np.ndarray, acc_z_g: np.ndarray,
            zrange_mm: np.ndarray, flow_dx: np.ndarray, flow_dy: np.ndarray, flow_squal: np.ndarray,
            x: np.ndarray, y: np.ndarray, z: np.ndarray, vx: np.ndarray, vy: np.ndarray, vz: np.ndarray,
            yaw: np.ndarray, wz: np.ndarray, sep: np.ndarray, terrain: np.ndarray, ax_b: np.ndarray,
            ay_b: np.ndarray, az: np.ndarray, tof_ok: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray,
            acc_bias_z: np.ndarray, gyro_bias_dps: np.ndarray, acc_bias_xy_g: np.ndarray, acc_bias_z_g: np.ndarray,
            rest_time: np.ndarray, step_count: np.ndarray, tof_seen: np.ndarray, step_value: np.ndarray) -> None:
    dt = cfg.dt
    for i in range(x.size):
        rest = at_rest[i]
        # Vehicles at rest re-learn their gyro and accelerometer biases (a running mean over rest_tau_s).
        if rest:
            rest_time[i] = rest_time[i] + dt
            w = dt / min(rest_time[i] + dt, cfg.rest_tau_s)
            gyro_bias_dps[i] += w * (gyro_z_dps[i] - gyro_bias_dps[i])
            acc_bias_xy_g[i, 0] += w * (acc_x_g[i] - acc_bias_xy_g[i, 0])
            acc_bias_xy_g[i, 1] += w * (acc_y_g[i] - acc_bias_xy_g[i, 1])
            acc_bias_z_g[i] += w * (acc_z_g[i] - 1.0 - acc_bias_z_g[i])
        else:
            rest_time[i] = 0.0
        # Heading: integrated gyro; accelerations in SI, biases removed.
        wz[i] = np.radians(gyro_z_dps[i] - gyro_bias_dps[i])
        yaw[i] = yaw[i] + wz[i] * dt
        c, sn = np.cos(yaw[i]), np.sin(yaw[i])
        cos_yaw[i], sin_yaw[i] = c, sn
        ax_b[i] = (acc_x_g[i] - acc_bias_xy_g[i, 0]) * G
        ay_b[i] = (acc_y_g[i] - acc_bias_xy_g[i, 1]) * G
        az[i] = (acc_z_g[i] - 1.0 - acc_bias_z_g[i]) * G
        tof_m = zrange_mm[i] * 0.001
        z[i], vz[i], terrain[i], acc_bias_z[i], step_count[i], tof_seen[i], step_value[i], tof_ok[i] = _height(
            cfg, tof_m, l1, l2, l3, z[i], vz[i], az[i], terrain[i], acc_bias_z[i], step_count[i],
            tof_seen[i], step_value[i])
        sep[i] = z[i] - terrain[i]
        # The flow sensor sees what the ToF sees: its reading scales the flow, a roof's edge at once
        # (`sep` takes a step only once it lasts, and the counts crossing an edge meanwhile were
        # scaled by the height beside it: most of a survey's drift).
        flow_height_m = tof_m if tof_ok[i] else sep[i]
        vx[i], vy[i] = _horizontal(cfg, flow_scale, flow_dx[i], flow_dy[i], flow_squal[i], c, sn, ax_b[i], ay_b[i],
                                   flow_height_m, vx[i], vy[i])
        if rest:
            vx[i], vy[i], vz[i] = 0.0, 0.0, 0.0
        x[i] = x[i] + vx[i] * dt
        y[i] = y[i] + vy[i] * dt


class Estimator:
    """Estimator for N vehicles; `update` takes one SensorSample and returns the State (the same
    object every time, its arrays updated in place)."""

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
        s = self.s
        f = np.asarray
        _update(self.cfg, self._flow_scale, *self._l, f(at_rest, dtype=bool), f(m.gyro_z_dps, dtype=float),
                f(m.acc_x_g, dtype=float), f(m.acc_y_g, dtype=float), f(m.acc_z_g, dtype=float),
                f(m.zrange_mm, dtype=float), f(m.flow_dx, dtype=float), f(m.flow_dy, dtype=float),
                f(m.flow_squal, dtype=float), s.x, s.y, s.z, s.vx, s.vy, s.vz, s.yaw, s.wz, s.sep, s.terrain,
                s.ax_b, s.ay_b, s.az, s.tof_ok, s.cos_yaw, s.sin_yaw, self.acc_bias_z, self.gyro_bias_dps,
                self.acc_bias_xy_g, self.acc_bias_z_g, self._rest_time, self._step_count, self._tof_seen,
                self._step_value)
        return s
