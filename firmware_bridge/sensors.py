"""The vehicle's sensors at their real rates, with noise, in the units of the Crazyflie log variables:
BMI088 gyro and accelerometer, VL53L1x ToF range over the floor height map, PMW3901 optical flow,
and the battery voltage."""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numba import njit

from firmware_bridge.atmosphere import G0
from firmware_bridge.params import PlantParams
from protocols.telemetry import SensorSample


class _Cell(Protocol):
    @property
    def voltage_v(self) -> np.ndarray: ...


class Body(Protocol):
    """What the sensors see of the vehicles (the plant): their motion, what is below, the cell."""

    p: PlantParams
    n: int
    t: float
    pos: np.ndarray  # (N, 3) m
    vel: np.ndarray  # (N, 3) m/s
    accel: np.ndarray  # (N, 3) m/s^2
    wz: np.ndarray  # rad/s
    cos_psi: np.ndarray
    sin_psi: np.ndarray
    floor_m: np.ndarray  # height of what is below

    @property
    def battery(self) -> _Cell: ...


@njit(cache=True)
def _read(p: tuple[float, ...], dt: float, tof_coeff: float, noise: np.ndarray, fresh: np.ndarray,
          spike: np.ndarray, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray, wz: np.ndarray,
          cos_psi: np.ndarray, sin_psi: np.ndarray, floor_m: np.ndarray, vbat: np.ndarray, gyro_bias: np.ndarray,
          acc_bias: np.ndarray, zrange_mm: np.ndarray, residue: np.ndarray, out: np.ndarray) -> None:
    """Every sensor of every vehicle once, into `out` (the SensorSample's fields but the time, as rows)."""
    (tof_max_m, tof_out_of_range_mm, tof_std_a_m, flow_min_h, flow_max_h, flow_counts, flow_theta, flow_noise,
     gyro_noise, acc_noise, vbat_noise) = p
    for i in range(wz.size):
        c, s = cos_psi[i], sin_psi[i]
        ax_b = c * accel[i, 0] + s * accel[i, 1]
        ay_b = -s * accel[i, 0] + c * accel[i, 1]
        vx_b = c * vel[i, 0] + s * vel[i, 1]
        vy_b = -s * vel[i, 0] + c * vel[i, 1]
        height = pos[i, 2] - floor_m[i]
        # ToF: a new reading only every tof_period; otherwise the last one is held.
        if fresh[i]:
            sigma = tof_std_a_m * np.exp(tof_coeff * (min(height, tof_max_m) - 2.5))
            reading = height + sigma * noise[6, i]
            if spike[i] >= 0.0:
                reading = 2.0 * max(height, 0.5) * spike[i]
            zrange_mm[i] = np.rint(tof_out_of_range_mm if height > tof_max_m else max(reading, 0.0) * 1000.0)
        # Optical flow: pixels moved since the last sample, counted in tenths (mm_flow.c), whole counts
        # reported and the fraction kept by the sensor for the next sample.
        valid = height > flow_min_h and height < flow_max_h
        scale = flow_counts * dt / flow_theta / max(height, flow_min_h)
        residue[i, 0] += scale * vx_b + flow_noise * noise[4, i]
        residue[i, 1] += scale * vy_b + flow_noise * noise[5, i]
        cx, cy = np.trunc(residue[i, 0]), np.trunc(residue[i, 1])
        residue[i, 0] -= cx
        residue[i, 1] -= cy
        if not valid:
            cx, cy = np.rint(3.0 * noise[4, i]), np.rint(3.0 * noise[5, i])
        out[0, i] = np.degrees(wz[i]) + gyro_bias[i] + gyro_noise * noise[0, i]
        out[1, i] = ax_b / G0 + acc_bias[i, 0] + acc_noise * noise[1, i]
        out[2, i] = ay_b / G0 + acc_bias[i, 1] + acc_noise * noise[2, i]
        out[3, i] = 1.0 + accel[i, 2] / G0 + acc_bias[i, 2] + acc_noise * noise[3, i]
        out[4, i] = zrange_mm[i]
        out[5, i], out[6, i] = cx, cy
        out[7, i] = 120.0 - 20.0 * height if valid else 0.0
        out[8, i] = vbat[i] + vbat_noise * noise[7, i]


class Sensors:
    """Per-vehicle sensor state: turn-on biases, the ToF sample being held, flow sub-count residue."""

    def __init__(self, p: PlantParams, n: int, rng: np.random.Generator) -> None:
        self.p = p
        self.rng = rng
        self.gyro_bias_dps = rng.normal(0.0, p.gyro_bias_dps, n)
        self.acc_bias_g = rng.normal(0.0, p.acc_bias_g, (n, 3))
        self.zrange_mm = np.zeros(n)
        self._tof_phase = rng.uniform(0.0, p.tof_period_s, n)  # sensors are not in lockstep
        self._flow_residue = np.zeros((n, 2))
        self._tof_coeff = math.log(p.tof_std_b_m / p.tof_std_a_m) / 1.5  # zranger2.c expCoeff
        self._no_spike = np.full(n, -1.0)
        self._pack = (p.tof_max_m, float(p.tof_out_of_range_mm), p.tof_std_a_m, p.flow_min_height_m,
                      p.flow_max_height_m, p.flow_counts_per_px * p.flow_npix, p.flow_thetapix_rad,
                      p.flow_noise_counts, p.gyro_noise_dps, p.acc_noise_g, p.vbat_noise_v)

    def read(self, plant: Body, dt: float) -> SensorSample:
        """Sample every sensor once (the ToF refreshes only when its 50 Hz period has elapsed)."""
        p, rng, n = self.p, self.rng, plant.n
        # One independent row per sensor axis (the battery voltage once shared the ToF's row):
        # gyro, acc x, y, z, flow x, y, ToF, battery.
        noise = rng.standard_normal((8, n))
        self._tof_phase += dt
        fresh = self._tof_phase >= p.tof_period_s
        spike = self._no_spike
        if fresh.any():
            self._tof_phase -= p.tof_period_s * fresh
            wild = rng.random(n) < p.tof_spike_prob
            if wild.any():  # (a wild reading's fraction of twice the height, drawn for those only)
                spike = np.full(n, -1.0)
                spike[wild] = rng.random(int(wild.sum()))
        out = np.empty((9, n))
        _read(self._pack, dt, self._tof_coeff, noise, fresh, spike, plant.pos, plant.vel, plant.accel, plant.wz,
              plant.cos_psi, plant.sin_psi, plant.floor_m, plant.battery.voltage_v, self.gyro_bias_dps,
              self.acc_bias_g, self.zrange_mm, self._flow_residue, out)
        return SensorSample(np.full(n, plant.t), *out)
