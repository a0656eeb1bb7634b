"""The raw sensor sample the vehicle reports at 100 Hz, in the units of the Crazyflie log variables.

This is the flight core's only window on the world: the same record carries one live vehicle's
log block (arrays of length 1) or a thousand simulated vehicles' sensors (length 1000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PWM_MAX = 65535  # u16 full scale of motor.m1..m4 and of the BEAVIS motor command
TOF_MIN_M = 0.1  # the VL53L1x's usable range: altitude hold relies on it, a reading at or above the top is none
TOF_MAX_M = 4.0


@dataclass
class SensorSample:
    """One sensor sample per vehicle; every field is an array with a leading batch axis."""

    t_s: np.ndarray  # vehicle time since boot
    gyro_z_dps: np.ndarray  # gyro.z
    acc_x_g: np.ndarray  # acc.x, body frame
    acc_y_g: np.ndarray  # acc.y
    acc_z_g: np.ndarray  # acc.z (1.0 at rest)
    zrange_mm: np.ndarray  # range.zrange, downward ToF; out-of-range readings are above 4000
    flow_dx: np.ndarray  # motion.deltaX, counts since the previous sample, +x body
    flow_dy: np.ndarray  # motion.deltaY
    flow_squal: np.ndarray  # motion.squal, 0..255 surface quality
    vbat_v: np.ndarray  # pm.vbat
