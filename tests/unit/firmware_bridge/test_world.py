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
