"""The AI-deck's front camera as rendered: people where the pinhole model puts them, walking the
paper's path in a gait, hidden by what stands in front of them, and the deck's two formats."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from firmware_bridge.aideck import RAW_ROWS, frame_bytes
from firmware_bridge.front_camera import NEAR_M, FrontCamera, FrontCameraParams, _box_rays, _expose
from firmware_bridge.people import Person, Walk, figure, person_like, random_walk, straight_walk
from firmware_bridge.terrain import Box
from protocols import cpx

STANDING = Walk(((3.0, 0.0),), 0.0, heading_rad=math.pi / 2)


def test_the_lens_is_bitcrazes_87_degrees_over_324_pixels() -> None:
    assert FrontCameraParams().focal_px == pytest.approx(162.0 / math.tan(math.radians(43.5)))


def test_a_person_ahead_is_drawn_where_the_pinhole_puts_them() -> None:
    """1.75 m tall, 3 m ahead, the camera at 1 m: feet at v = 162 + f/3, head top at 162 - 0.75 f/3."""
    cam = FrontCamera()
    img, seen = cam.render((0.0, 0.0, 1.0), 0.0, 0.0, [Person(7, STANDING)])
    f = cam.p.focal_px
    (s,) = seen
    assert s.person_id == 7 and s.distance_m == pytest.approx(3.0) and s.visible_fraction == 1.0
    x0, y0, x1, y1 = s.box
    assert y0 == pytest.approx(162 - 0.75 * f / 3, abs=4) and y1 == pytest.approx(162 + f / 3, abs=6)
    assert (x0 + x1) / 2 == pytest.approx(162, abs=4)
    empty, none = cam.render((0.0, 0.0, 1.0), 0.0, 0.0, [])
    assert none == [] and np.abs(img.astype(int) - empty.astype(int))[int(y0):int(y1), int(x0):int(x1)].mean() > 10


def test_a_person_behind_the_camera_or_a_box_is_not_seen() -> None:
    cam = FrontCamera()
    _, behind = cam.render((0.0, 0.0, 1.0), math.pi, 0.0, [Person(1, STANDING)])
    _, hidden = cam.render((0.0, 0.0, 1.0), 0.0, 0.0, [Person(1, STANDING)], [Box(1.5, 2.0, -1.0, 1.0, 2.2)])
    _, half = cam.render((0.0, 0.0, 1.0), 0.0, 0.0, [Person(1, STANDING)], [Box(1.5, 2.0, -1.0, 1.0, 0.9)])
    assert behind == [] and hidden == []
    assert 0.2 < half[0].visible_fraction < 0.8  # (the legs behind a low box)


def _f32(values: list[float]) -> np.ndarray:
    return np.array(values, dtype=np.float32)


def test_a_boxs_rays_enter_it_where_the_slabs_say() -> None:
    """The compiled slab test on rays worked by hand against the box x 2..3, y -0.5..0.5, z 0..1.5:
    through its near face (depth 2), over its top, into the floor before it, down onto its top
    along two faces' planes, one behind something nearer, and a box within NEAR_M of the lens."""
    lo, hi, lit = _f32([2.0, -0.5, 0.0]), _f32([3.0, 0.5, 1.5]), _f32([0.1, 0.2, 0.3])
    shade, depth = np.zeros(5, np.float32), _f32([9.0, 9.0, 9.0, 9.0, 1.0])  # (something nearer in the last)
    ahead, sideways, up = _f32([1] * 5), _f32([0, 0, 0, 0, 0.1]), _f32([0, -0.3, 0.4, -0.6, 0])
    _box_rays(lo, hi, _f32([0, 0, 1]), ahead, sideways, up, lit, shade, depth)
    assert shade.tolist() == pytest.approx([0.1, 0.1, 0, 0, 0]) and depth.tolist() == [2.0, 2.0, 9.0, 9.0, 1.0]
    shade, depth = np.zeros(1, np.float32), _f32([9.0])
    _box_rays(lo, hi, _f32([2.5, 0.0, 3.0]), _f32([0.0]), _f32([0.0]), _f32([-1.0]), lit, shade, depth)
    assert shade[0] == pytest.approx(0.3) and depth[0] == 1.5
    shade, depth = np.zeros(1, np.float32), _f32([9.0])
    _box_rays(_f32([NEAR_M / 2, -1, 0]), hi, _f32([0, 0, 1]), _f32([1.0]), _f32([0.0]), _f32([0.0]), lit, shade, depth)
    assert depth[0] == 9.0  # (nearer than the lens draws)


def test_the_sensor_reads_signal_and_noise_as_the_formula_says() -> None:
    """The compiled exposure against the formula in numpy, to the bit: signal x gain x fall-off,
    plus sqrt(read^2 + shot x signal) standard normals, clipped to 8 bits."""
    rng = np.random.default_rng(4)
    blurred, fall_off = rng.random(5000, dtype=np.float32) * 1.6, rng.random(5000, dtype=np.float32)
    noise, out = rng.standard_normal(5000, dtype=np.float32) * 3, np.empty(5000, np.uint8)
    _expose(blurred, np.float32(255.0 * 0.8), fall_off, np.float32(6.25), np.float32(0.015), noise, out)
    dn = blurred * np.float32(255.0 * 0.8) * fall_off
    want = np.clip(dn + np.sqrt(np.float32(6.25) + np.float32(0.015) * np.maximum(dn, 0)) * noise, 0, 255)
    assert np.array_equal(out, want.astype(np.uint8)) and out.min() == 0 and out.max() == 255


def test_a_crowd_is_drawn_nearest_in_front() -> None:
    """Four people of varied looks: each where the pinhole puts them, the nearest hiding part of
    the one behind them."""
    rng = np.random.default_rng(9)
    crowd = [person_like(i, Walk(((d, y),), 0.0, heading_rad=rng.uniform(0, 6.3)), rng)
             for i, (d, y) in enumerate(((2.0, 0.0), (4.0, 0.3), (3.0, 1.2), (3.5, -1.3)))]
    _, seen = FrontCamera().render((0.0, 0.0, 1.0), 0.0, 0.0, crowd)
    by_id = {s.person_id: s for s in seen}
    assert set(by_id) == {0, 1, 2, 3}
    assert by_id[1].visible_fraction < 0.6 < by_id[0].visible_fraction  # (behind person 0)
    assert by_id[2].box[2] < 162 < by_id[3].box[0]  # (y > 0 is to the camera's left)


def test_the_papers_walk_goes_20_m_at_1_mps_and_its_legs_swing() -> None:
    walk = straight_walk((0.0, 0.0), 0.0)
    assert walk.at(10.0)[:2] == pytest.approx((10.0, 0.0)) and walk.at(30.0)[:2] == pytest.approx((20.0, 0.0))
    assert walk.at(30.0)[3] == 0.0  # (standing at its end)
    p = Person(1, walk)
    spread = [abs(figure(p, t).limbs[1].b[0] - figure(p, t).limbs[6].b[0]) for t in np.arange(0, 3, 0.05)]
    assert max(spread) > 0.4 and min(spread) < 0.1  # (the ankles pass each other every step)
    rw = random_walk(np.random.default_rng(1), (-2.0, -2.0), (2.0, 2.0))
    assert all(-2 <= v <= 2 for t in range(40) for v in rw.at(t)[:2])


def test_the_deck_sends_jpeg_at_324x324_and_the_stock_raw_window() -> None:
    img, _ = FrontCamera().render((0.0, 0.0, 1.0), 0.0, 0.0, [Person(1, STANDING)])
    header, data = frame_bytes(img, "jpeg")
    assert (header.width, header.height, header.format) == (324, 324, cpx.Format.JPEG)
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert decoded is not None and np.abs(decoded.astype(int) - img.astype(int)).mean() < 4
    header, data = frame_bytes(img, "raw")
    assert (header.width, header.height, header.size) == (324, RAW_ROWS, 324 * 244)
    assert data == img[40:284].tobytes()
