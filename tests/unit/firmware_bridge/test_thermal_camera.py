"""The emulated thermal camera is a part, not the station's model of one: a fixed pattern of its
own pixels, a field of view and a mounting off by a calibration's error."""

from __future__ import annotations

import math

import numpy as np

from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.thermal import PATTERN_REF_C, ThermalCamera, ThermalCameraParams
from protocols.appchannel import THERMAL_SHAPE


def test_each_pixel_keeps_its_own_offset_and_gain_frame_after_frame() -> None:
    """Over a uniform floor at 15 C the mean of many frames is the part's pattern (the noise
    averages away, the pattern does not), and a second part has another."""
    floor = Terrain(floor_c=15.0)
    cam = ThermalCamera(np.random.default_rng(1))
    frames = np.array([cam.capture(np.array([0.0, 0.0, 1.0]), 0.0, floor, 0.0) for _ in range(400)])
    pattern = frames.mean(axis=0) - 15.0
    expected = cam.offset_c + (cam.gain - 1.0) * (15.0 - PATTERN_REF_C)
    assert np.abs(pattern - expected).max() < 0.15  # (0.5 C noise over 400 frames: 0.025 C)
    assert 0.2 < float(expected.std()) < 0.4
    other = ThermalCamera(np.random.default_rng(2))
    assert np.corrcoef(cam.offset_c.ravel(), other.offset_c.ravel())[0, 1] < 0.2
    flat = ThermalCamera(np.random.default_rng(1), ThermalCameraParams(pattern_offset_c=0.0, pattern_gain=0.0))
    assert float(np.abs(flat.capture(np.array([0.0, 0.0, 1.0]), 0.0, floor, 0.0) - 15.0).max()) < 2.5


def test_the_mounting_tilt_moves_what_the_middle_pixels_see() -> None:
    """A hot strip along y at x = 0 under the camera at 1 m: the nominal camera sees it in the two
    middle rows; the part, pitched 2 degrees, sees it 3.5 cm (tan 2 deg) off, half a row along."""
    strip = Terrain([Box(-0.02, 0.02, -5.0, 5.0, 0.0, temp_c=60.0)], floor_c=10.0)
    rows = {}
    for pitch in (0.0, 2.0):
        part = ThermalCameraParams(tilt_deg=(0.0, pitch), noise_c=0.0, pattern_offset_c=0.0, pattern_gain=0.0,
                                   fov_error=(0.0, 0.0))
        cam = ThermalCamera(np.random.default_rng(0), part)
        frame = cam.capture(np.array([0.0, 0.0, 1.0]), 0.0, strip, 0.0)
        profile = frame.mean(axis=1)  # along the rows, front (+x) first
        rows[pitch] = float(np.sum(np.arange(THERMAL_SHAPE[0]) * (profile - 10.0)) / np.sum(profile - 10.0))
    row_m = 2.0 * math.tan(math.radians(ThermalCameraParams().fov_along_deg / 2.0)) / THERMAL_SHAPE[0]
    assert abs(rows[0.0] - (THERMAL_SHAPE[0] - 1) / 2.0) < 0.05
    assert abs(abs(rows[2.0] - rows[0.0]) * row_m - math.tan(math.radians(2.0))) < 0.01
