"""What the emulated ToF and thermal camera see of a world: roofs at their heights, leaks on them,
the ground."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.thermal import ThermalCamera
from firmware_bridge.world import terrain
from protocols.world import block


def test_the_tof_and_the_camera_see_roofs_leaks_and_the_ground() -> None:
    w = block()
    t = terrain(w)
    e, leak = next(r for r in w.roofs if r.name == "E"), next(r for r in w.roofs if r.name == "E").leaks[0]
    x, y = np.array([-4.0, -2.6, 0.0, leak.x]), np.array([3.0, 1.2, 0.0, leak.y])  # L's arm, its foot, the street
    h = t.height(x, y, 0.0)
    assert h[0] == e.height_m and h[1] == e.height_m and h[2] == 0.0 and h[3] == pytest.approx(e.height_m, abs=0.01)
    assert t.height(np.array([-2.6]), np.array([3.0]), 0.0)[0] == 0.0  # (inside the L's bounding box, off it)
    down = np.array([[0.0, 0.0, -1.0]])
    assert t.seen_from_above(np.array([leak.x, leak.y, 2.0]), down, 0.0)[0] == leak.temp_c
    assert t.seen_from_above(np.array([-4.3, 1.0, 2.0]), down, 0.0)[0] == e.temp_c
    assert t.seen_from_above(np.array([0.0, 0.0, 2.0]), down, 0.0)[0] == w.ground_c


def test_two_blocks_in_one_batch_give_each_vehicle_its_own_tof_and_frames() -> None:
    """Per-vehicle worlds: two vehicles at the same place over two different blocks (the built-in
    one's roof A, and an empty room) range and image their own floor, not each other's."""
    from firmware_bridge.plant import Plant
    from firmware_bridge.terrain import Terrain, Terrains
    from firmware_bridge.thermal import ThermalCamera
    from protocols.world import World

    w = block()
    roof_a = next(r for r in w.roofs if r.name == "A")
    room = World.model_validate({"ground_c": 15.0, "walls": {"min": [-6.0, -5.0], "max": [6.0, 5.0], "height_m": 3.0},
                                 "roofs": []})
    grounds = Terrains([terrain(w), terrain(room)])
    over_a = np.array([-4.0, -2.0, 1.8])  # above roof A, clear of its leak
    plant = Plant(2, seed=1, terrain=grounds, start_pos=over_a)
    for _ in range(40):
        plant.step(np.full((2, 4), 20_000.0), 0.01)
    assert plant.floor_m[0] == roof_a.height_m and plant.floor_m[1] == 0.0
    tof_m = plant.sensors.zrange_mm / 1000.0
    assert abs((tof_m[1] - tof_m[0]) - roof_a.height_m) < 0.05  # each ranges its own floor
    frames = [ThermalCamera(np.random.default_rng(0)).capture(plant.pos[i], 0.0, grounds.of(i), plant.t)
              for i in range(2)]
    centre = tuple(d // 2 for d in frames[0].shape)
    assert abs(frames[0][centre] - roof_a.temp_c) < 1.5  # roof A below the one, the room's floor below the other
    assert abs(np.median(frames[1]) - room.ground_c) < 1.5 and abs(np.median(frames[0]) - w.ground_c) < 1.5
    with pytest.raises(ValueError, match="1 terrains for 2 vehicles"):
        Plant(2, terrain=Terrains([Terrain()]))


def _seen_by_definition(t: Terrain, origin: np.ndarray, rays: np.ndarray, at_s: float) -> np.ndarray:
    """What each ray meets, surface by surface from each surface's own `there` and `covers`: the
    highest top it crosses on that surface (the first given of equal tops), else the floor."""
    temp, best = np.full(len(rays), t.floor_c), np.full(len(rays), -np.inf)
    for b in t.boxes:
        if b.there(at_s) and b.top_m <= origin[2]:
            s = (origin[2] - b.top_m) / -rays[:, 2]
            hit = b.covers(origin[0] + s * rays[:, 0], origin[1] + s * rays[:, 1]) & (b.top_m > best)
            best = np.where(hit, b.top_m, best)
            temp = np.where(hit, t.floor_c if b.temp_c is None else b.temp_c, temp)
    return temp


@pytest.mark.parametrize("world", ["block", "crowded"])
def test_the_compiled_scans_see_what_each_surface_says_it_covers(world: str) -> None:
    """The terrain's compiled height and ray scans (which stop at the first surface, highest first,
    and skip what lies outside the footprint) against every surface asked in turn: the built-in
    block and the world at every limit, with a box that comes and goes and one under another."""
    from protocols.world import crowded

    rng = np.random.default_rng(5)
    base = terrain(block() if world == "block" else crowded())
    extra = (Box(-1.0, 1.0, -1.0, 1.0, 0.7, appears_s=2.0, removed_s=4.0, temp_c=40.0),
             Box(-0.5, 0.5, -0.5, 0.5, 0.7, temp_c=30.0), Box(-3.0, 3.0, -0.2, 0.2, 0.0, temp_c=50.0))
    t = Terrain(base.boxes + extra, floor_c=base.floor_c)
    xs, ys = rng.uniform(-6, 6, 4000), rng.uniform(-5, 5, 4000)
    camera = ThermalCamera(np.random.default_rng(0))
    for at_s in (0.0, 3.0, 5.0):
        want = np.zeros_like(xs)
        for b in t.boxes:
            if b.there(at_s):
                want = np.where(b.covers(xs, ys), np.maximum(want, b.top_m), want)
        assert np.array_equal(t.height(xs, ys, at_s), want)
        for origin in (np.array([0.1, -0.2, 3.9]), np.array([-2.6, 1.1, 1.0]), np.array([0.0, 0.0, 0.65])):
            yaw = rng.uniform(0, 2 * np.pi)
            rays = np.c_[camera._body @ np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]]),
                         -np.ones(len(camera._body))]
            assert np.array_equal(t.seen_from_above(origin, rays, at_s), _seen_by_definition(t, origin, rays, at_s))
