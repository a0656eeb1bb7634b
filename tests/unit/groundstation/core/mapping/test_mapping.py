"""The survey's maps without a vehicle: frames from the emulated camera projected back onto a known
block match its temperatures, a known height map gives its roofs and their warm regions, a survey
over no roof finds none, and the products (PNG, CSV) say what they show."""

from __future__ import annotations

import csv
import io
import math

import cv2
import numpy as np
import pytest

from firmware_bridge.thermal import ThermalCamera
from firmware_bridge.world import terrain
from groundstation.core.mapping.grid import Grid, GridError
from groundstation.core.mapping.height_map import HeightMap
from groundstation.core.mapping.products import (
    AXIS_PX,
    OUTLINE_RGB,
    SCALE_PX,
    colour_range,
    map_png,
    roof_table_csv,
    shade,
)
from groundstation.core.mapping.roofs import _warm_regions, against_world, find_roofs
from groundstation.core.mapping.thermal_map import ThermalMap
from protocols.world import World, outlines

WORLD = World.model_validate({"ground_c": 8.0, "roofs": [
    {"name": "low", "box": [-2.0, -1.0, -0.4, 1.0], "height_m": 0.3, "temp_c": 12.0,
     "leaks": [{"x": -1.2, "y": 0.2, "size_m": 0.3, "temp_c": 25.0}]},
    {"name": "high", "box": [0.4, -0.8, 1.8, 0.9], "height_m": 0.8, "temp_c": 10.5}]})
GRID = Grid.around((-2.6, -1.6), (2.4, 1.6), 0.05)


def _truth() -> tuple[np.ndarray, np.ndarray]:
    """The top surface's temperature and height at each cell's centre."""
    xs, ys = GRID.centres()
    t, temp = terrain(WORLD), np.full(GRID.shape, WORLD.ground_c)
    for b in t.boxes:
        temp = np.where(b.covers(xs, ys), WORLD.ground_c if b.temp_c is None else b.temp_c, temp)
    return temp, t.height(xs, ys, 0.0)


def _lines(step_m: float = 0.05) -> list[tuple[float, float]]:
    """A lawnmower over the grid along x, 0.6 m between lines."""
    return [(x, y) for y in np.arange(-1.5, 1.6, 0.6) for x in np.arange(-2.5, 2.4, step_m)]


def test_frames_projected_back_onto_a_known_block_give_its_temperatures() -> None:
    camera, ground = ThermalCamera(np.random.default_rng(3)), terrain(WORLD)
    temp, height = _truth()
    tm = ThermalMap(GRID)
    for x, y in _lines(0.1):
        h = float(ground.height(np.array([x]), np.array([y]), 0.0)[0])
        z, yaw = h + 0.75, 0.4
        tm.add(camera.capture(np.array([x, y, z]), yaw, ground, 0.0), x, y, z, yaw, 0.75, height)
    mean, seen = tm.mean_c(), np.isfinite(tm.mean_c())
    assert seen.mean() > 0.97 and (tm.count()[seen] >= 1).all()
    # Away from the edges (where a pixel straddles two surfaces) it is the sensor's noise, averaged down.
    inner = cv2.erode((np.abs(np.gradient(temp)[0]) + np.abs(np.gradient(temp)[1]) == 0).astype(np.uint8),
                      np.ones((5, 5), np.uint8)).astype(bool) & seen
    err = (mean - temp)[inner]
    assert np.sqrt(np.mean(err**2)) < 0.3 and abs(float(err.mean())) < 0.1
    assert np.sqrt(np.mean((mean - temp)[seen] ** 2)) < 1.0  # edges and the leak's included: the sensor's +-1 C
    leak = mean[np.abs(GRID.centres()[0] + 1.2) < 0.1][:, None]
    assert np.nanmax(leak) > 22.0  # the 25 C leak, 0.3 m across, is there
    conf = tm.confidence()
    assert conf[seen].min() > 0.0 and conf[seen].max() <= 1.0 and float(np.median(conf[seen])) > 0.9


def _height_map(noise_m: float = 0.005) -> HeightMap:
    """ToF samples along the lawnmower's lines over the block: stripes 0.6 m apart."""
    rng = np.random.default_rng(0)
    hm = HeightMap(GRID)
    pts = np.array(_lines(0.03))
    h = terrain(WORLD).height(pts[:, 0], pts[:, 1], 0.0)
    z = h + 0.75 + rng.normal(0.0, 0.01, len(pts))
    hm.add(pts[:, 0], pts[:, 1], z, z - h + rng.normal(0.0, noise_m, len(pts)))
    return hm


def test_the_roofs_are_found_in_a_known_height_map_with_their_figures() -> None:
    hm = _height_map()
    temp, _ = _truth()
    found = find_roofs(hm, temp, within_m=0.6)
    assert len(found.roofs) == 2
    matches = {m.name: m for m in against_world(found, GRID, [(o.name, o.corners) for o in outlines(WORLD)])}
    assert all(m.found is not None and m.area_error_pct is not None and abs(m.area_error_pct) < 10.0
               for m in matches.values()), matches
    low = found.roofs[matches["low"].found - 1]  # type: ignore[operator]
    high = found.roofs[matches["high"].found - 1]  # type: ignore[operator]
    assert low.height_m == pytest.approx(0.3, abs=0.02) and high.height_m == pytest.approx(0.8, abs=0.02)
    assert low.median_c == pytest.approx(12.0) and low.warm_threshold_c == pytest.approx(15.0)
    assert len(low.warm_regions) == 1 and low.warm_area_m2 == pytest.approx(0.09, rel=0.35)
    (leak,) = low.warm_regions
    assert math.dist((leak.x_m, leak.y_m), (-1.2, 0.2)) < 0.08 and leak.max_c == pytest.approx(25.0)
    assert low.warm_share_pct == pytest.approx(100 * low.warm_area_m2 / low.area_m2, abs=0.01)
    assert high.warm_regions == () and high.warm_area_m2 == 0.0
    hotter = find_roofs(hm, temp, within_m=0.6, warm_threshold_c=11.0)  # the user's own threshold
    assert all(r.warm_threshold_c == 11.0 for r in hotter.roofs) and any(r.warm_share_pct > 90 for r in hotter.roofs)


def test_without_the_thermal_map_the_edges_stay_midway_and_a_survey_over_no_roof_finds_none() -> None:
    coarse = find_roofs(_height_map(), None, within_m=0.6)
    assert len(coarse.roofs) == 2 and all(r.mean_c is None and r.warm_area_m2 == 0.0 for r in coarse.roofs)
    flat = HeightMap(GRID)
    pts = np.array(_lines())
    flat.add(pts[:, 0], pts[:, 1], np.full(len(pts), 0.75), np.full(len(pts), 0.75))
    assert find_roofs(flat, np.full(GRID.shape, 8.0), within_m=0.6).roofs == ()
    assert find_roofs(HeightMap(GRID), None, within_m=0.6).roofs == ()  # nothing sampled at all


def test_the_map_picture_and_the_table_say_what_they_show() -> None:
    temp, _ = _truth()
    found = find_roofs(_height_map(), temp, within_m=0.6)
    png = cv2.imdecode(np.frombuffer(map_png(temp, found, "C"), np.uint8), cv2.IMREAD_COLOR)
    assert png is not None
    assert png.shape[0] == GRID.ny * SCALE_PX and png.shape[1] > GRID.nx * SCALE_PX  # the scale beside it
    outline_bgr = OUTLINE_RGB[::-1]
    assert (np.all(png == outline_bgr, axis=2)).sum() > 100  # the roofs outlined
    matches = against_world(found, GRID, [(o.name, o.corners) for o in outlines(WORLD)])
    rows = list(csv.reader(io.StringIO(roof_table_csv(found.roofs, matches))))
    assert rows[0][:4] == ["roof", "x [m]", "y [m]", "area [m2]"] and "warm_share [%]" in rows[0]
    assert "world_roof" in rows[0] and {r[rows[0].index("world_roof")] for r in rows[1:]} == {"low", "high"}
    assert len(rows) == 3


def test_the_picture_has_axes_in_metres_named_roofs_and_a_scale_that_keeps_the_leak() -> None:
    """The leak (25 C) on roofs of 10.5-12 C over 8 C ground: the scale's top is the leak, not a
    percentile below it, and the roofs keep the lower four fifths; the axes' margins hold the
    room's metres, and the roofs are labelled with the world's names where given."""
    temp, _ = _truth()
    lo, knee, hi = colour_range(temp)
    assert hi == 25.0 and lo == 8.0 and knee < 25.0
    leak_rgb, roof_rgb = shade(np.array([25.0, 12.0]), lo, knee, hi)
    assert tuple(leak_rgb) == tuple(shade(np.array([1.0]), 0.0, 1.0, 1.0)[0])  # (the scale's hottest colour)
    assert tuple(roof_rgb) != tuple(leak_rgb)
    found = find_roofs(_height_map(), temp, within_m=0.6)
    plain = cv2.imdecode(np.frombuffer(map_png(temp, found, "C", GRID), np.uint8), cv2.IMREAD_COLOR)
    assert plain is not None and plain.shape[0] == GRID.ny * SCALE_PX + AXIS_PX
    row = GRID.ny * SCALE_PX + 2  # just under the map: the ticks, one a metre (x from -2.6 to 2.4: -2 .. 2)
    ticks = np.flatnonzero(np.all(plain[row, :AXIS_PX + GRID.nx * SCALE_PX] == 0, axis=1))
    want = [AXIS_PX + round((x - GRID.x0) / GRID.cell_m * SCALE_PX) for x in (-2.0, -1.0, 0.0, 1.0, 2.0)]
    assert list(ticks) == want
    matches = against_world(found, GRID, [(o.name, o.corners) for o in outlines(WORLD)])
    names = {m.found: m.name for m in matches if m.found is not None}
    named = cv2.imdecode(np.frombuffer(map_png(temp, found, "C", GRID, names), np.uint8), cv2.IMREAD_COLOR)
    assert named is not None and set(names.values()) == {"low", "high"} and named.shape == plain.shape
    assert (np.all(named == OUTLINE_RGB[::-1], axis=2)).sum() > (np.all(plain == OUTLINE_RGB[::-1], axis=2)).sum()


def test_a_grid_past_any_survey_is_refused_naming_its_size() -> None:
    with pytest.raises(GridError, match="more than"):
        Grid.around((0.0, 0.0), (500.0, 500.0), 0.05)
    with pytest.raises(GridError, match="positive"):
        Grid.around((0.0, 0.0), (1.0, 1.0), 0.0)


def _leaks_map(centres: list[tuple[float, float]], temp_c: float = 25.0, seed: int = 0) -> tuple[Grid, np.ndarray]:
    """A 2 m roof at 12 C with 0.25 m leaks at `centres`, blurred as a 5 cm map of them is (a
    pixel's footprint), with the sensor's noise."""
    grid = Grid(-1.0, -1.0, 0.05, 40, 40)
    xs, ys = grid.centres()
    temp = np.full(xs.shape, 12.0)
    for x, y in centres:
        temp[(abs(xs - x) <= 0.125) & (abs(ys - y) <= 0.125)] = temp_c
    temp = cv2.GaussianBlur(temp, (0, 0), 1.6) + np.random.default_rng(seed).normal(0.0, 0.3, temp.shape)
    return grid, temp


def test_two_leaks_whose_blur_runs_together_are_two_warm_regions_and_one_leak_one() -> None:
    two = [(-0.2, 0.0), (0.15, 0.05)]
    grid, temp = _leaks_map(two)
    warm = temp > 15.0
    assert cv2.connectedComponents(warm.astype(np.uint8), connectivity=8)[0] == 2  # (one region and the rest)
    regions = _warm_regions(warm, temp, grid)
    assert len(regions) == 2
    for r, (x, y) in zip(sorted(regions, key=lambda r: r.x_m), two, strict=True):
        assert math.dist((r.x_m, r.y_m), (x, y)) < 0.05 and r.max_c > 20.0
    assert sum(r.area_m2 for r in regions) == pytest.approx(warm.sum() * grid.cell_area_m2)
    for seed in range(5):  # one leak, whatever the noise, is one region
        grid, temp = _leaks_map([(0.1, -0.1)], seed=seed)
        (one,) = _warm_regions(temp > 15.0, temp, grid)
        assert math.dist((one.x_m, one.y_m), (0.1, -0.1)) < 0.05
    grid, temp = _leaks_map([(-0.06, 0.0), (0.06, 0.0)])  # (touching: one patch, one region)
    assert len(_warm_regions(temp > 15.0, temp, grid)) == 1
