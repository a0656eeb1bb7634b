"""The vehicle's sensors at their real rates, with noise, in the units of the Crazyflie log variables:
BMI088 gyro and accelerometer, VL53L1x ToF range over the floor height map, PMW3901 optical flow,
and the battery voltage."""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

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

    def read(self, plant: Body, dt: float) -> SensorSample:
        """Sample every sensor once (the ToF refreshes only when its 50 Hz period has elapsed)."""
        p, rng, n = self.p, self.rng, plant.n
        # One independent row per sensor axis (the battery voltage once shared the ToF's row).
        noise = rng.standard_normal((8, n))
        n_gyro, n_ax, n_ay, n_az, n_fx, n_fy, n_tof, n_vbat = noise
        c, s = plant.cos_psi, plant.sin_psi
        a = plant.accel
        ax_b = c * a[:, 0] + s * a[:, 1]
        ay_b = -s * a[:, 0] + c * a[:, 1]
        vx_b = c * plant.vel[:, 0] + s * plant.vel[:, 1]
        vy_b = -s * plant.vel[:, 0] + c * plant.vel[:, 1]
        height = plant.pos[:, 2] - plant.floor_m

        # ToF: a new reading only every tof_period; otherwise the last one is held.
        self._tof_phase += dt
        fresh = self._tof_phase >= p.tof_period_s
        if fresh.any():
            self._tof_phase -= p.tof_period_s * fresh
            sigma = p.tof_std_a_m * np.exp(self._tof_coeff * (np.minimum(height, p.tof_max_m) - 2.5))
            reading = height + sigma * n_tof
            spike = np.flatnonzero(rng.random(n) < p.tof_spike_prob)
            if spike.size:
                # The same draw as rng.uniform(0, high), whose array bound takes a path ten times slower.
                reading[spike] = 2.0 * np.maximum(height[spike], 0.5) * rng.random(spike.size)
            reading_mm = np.where(height > p.tof_max_m, p.tof_out_of_range_mm, np.maximum(reading, 0.0) * 1000.0)
            self.zrange_mm = np.where(fresh, np.rint(reading_mm), self.zrange_mm)

        # Optical flow: pixels moved since the last sample, counted in tenths (mm_flow.c), whole counts
        # reported and the fraction kept by the sensor for the next sample.
        valid = (height > p.flow_min_height_m) & (height < p.flow_max_height_m)
        scale = p.flow_counts_per_px * p.flow_npix * dt / p.flow_thetapix_rad / np.maximum(height, p.flow_min_height_m)
        self._flow_residue[:, 0] += scale * vx_b + p.flow_noise_counts * n_fx
        self._flow_residue[:, 1] += scale * vy_b + p.flow_noise_counts * n_fy
        counts = np.trunc(self._flow_residue)
        self._flow_residue -= counts
        counts = np.where(valid[:, None], counts, np.rint(3.0 * noise[4:6].T))
        squal = np.where(valid, 120.0 - 20.0 * height, 0.0)

        return SensorSample(
            t_s=np.full(n, plant.t),
            gyro_z_dps=np.degrees(plant.wz) + self.gyro_bias_dps + p.gyro_noise_dps * n_gyro,
            acc_x_g=ax_b / G0 + self.acc_bias_g[:, 0] + p.acc_noise_g * n_ax,
            acc_y_g=ay_b / G0 + self.acc_bias_g[:, 1] + p.acc_noise_g * n_ay,
            acc_z_g=1.0 + a[:, 2] / G0 + self.acc_bias_g[:, 2] + p.acc_noise_g * n_az,
            zrange_mm=self.zrange_mm.copy(),
            flow_dx=counts[:, 0],
            flow_dy=counts[:, 1],
            flow_squal=squal,
            vbat_v=plant.battery.voltage_v + p.vbat_noise_v * n_vbat,
        )
