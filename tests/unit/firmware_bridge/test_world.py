"""What the emulated ToF and thermal camera see of a world: roofs at their heights, leaks on them,
the ground."""

from __future__ import annotations

import numpy as np
import pytest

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
