"""The simulated sensors: every axis carries its own noise, unrelated to any other's."""

from __future__ import annotations

import numpy as np

from firmware_bridge.plant import Plant


def test_tof_battery_and_gyro_noise_are_independent() -> None:
    n = 4000
    plant = Plant(n, seed=3, start_pos=np.array([0.0, 0.0, 3.0]))  # ToF noise ~1 cm here
    sample = plant.step(np.zeros((n, 4)), 0.01)
    height = plant.pos[:, 2] - plant.floor_m
    fresh = sample.zrange_mm > 0  # the ToF readings taken in this step
    tof = sample.zrange_mm / 1000.0 - height
    vbat = sample.vbat_v - plant.battery.voltage_v
    gyro = sample.gyro_z_dps - np.degrees(plant.wz) - plant.sensors.gyro_bias_dps
    keep = fresh & (np.abs(tof - np.median(tof[fresh])) < 0.06)  # no spikes
    assert keep.sum() > 1000
    residuals = np.stack([tof[keep], vbat[keep], gyro[keep]])
    assert residuals.std(axis=1).min() > 0
    corr = np.corrcoef(residuals)
    assert np.abs(corr[np.triu_indices(3, 1)]).max() < 0.1, corr
