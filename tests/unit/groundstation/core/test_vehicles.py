"""Who a fleet's vehicles are: ids and colours from their place (so the same after a restart),
homes apart (over a world, clear of its roofs), and each one's own run and log directories and
seed; the first a single vehicle's."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest

from firmware_bridge.__main__ import home_spec
from groundstation.core.config import ServeSettings, SessionConfig
from groundstation.core.vehicles import HOME_SPACING_M, VEHICLES_MAX, fleet_settings, homes
from protocols.world import World, block, covers


def _settings(tmp_path: Path) -> ServeSettings:
    return ServeSettings(session=SessionConfig(seed=7, log_dir=str(tmp_path / "logs"), run_dir=str(tmp_path / "run")),
                         data_dir=tmp_path)


def test_each_vehicle_has_its_own_files_seed_and_home_and_the_first_a_single_vehicles(tmp_path: Path) -> None:
    settings = _settings(tmp_path)
    fleet = fleet_settings(settings, 3)
    assert [v.id for v, _ in fleet] == ["b1", "b2", "b3"]
    assert len({v.colour for v, _ in fleet}) == 3
    assert fleet[0][1] == settings  # (a station started with one vehicle and later three finds it again)
    assert [v.home_m for v, _ in fleet] == [(0.0, 0.0), (0.0, HOME_SPACING_M), (0.0, 2 * HOME_SPACING_M)]
    sessions = [s.session for _, s in fleet]
    for key in ("run_dir", "log_dir", "seed", "home_m"):
        assert len({getattr(s, key) for s in sessions}) == 3, key
    assert sessions[2].log_dir == str(tmp_path / "logs" / "b3") and sessions[2].home_m == fleet[2][0].home_m
    assert fleet_settings(settings, 3) == fleet  # (the same fleet every time it is started)


@pytest.mark.parametrize("n", [0, VEHICLES_MAX + 1])
def test_a_fleet_too_small_or_too_large_is_refused_by_its_size(tmp_path: Path, n: int) -> None:
    with pytest.raises(ValueError, match=f"not {n}"):
        fleet_settings(_settings(tmp_path), n)


@pytest.mark.parametrize("text", ["1", "1,2,3", "a,b", "nan,0", "1,inf"])
def test_the_emulators_home_is_two_finite_metres(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="X,Y"):
        home_spec(text)
    assert home_spec("1.5,-2") == (1.5, -2.0)


def test_over_a_world_each_vehicle_is_set_down_clear_of_its_roofs_and_inside_its_walls() -> None:
    world = block()
    places = homes((0.0, 0.0), VEHICLES_MAX, world)
    assert places[:3] == [(0.0, 0.0), (0.0, 4.0), (2.0, 0.0)]  # ((0, 2) stands on roof F)
    assert len(set(places)) == VEHICLES_MAX
    for x, y in places:
        assert all(not covers(r.corners(), np.array(x), np.array(y)) for r in world.roofs)
        assert world.walls.min[0] < x < world.walls.max[0] and world.walls.min[1] < y < world.walls.max[1]
    for a in places:  # (the lattice keeps them apart)
        assert all(math.dist(a, b) >= HOME_SPACING_M for b in places if b != a)
    small = World.model_validate({"walls": {"min": [-1.0, -1.0], "max": [3.0, 1.0]}})
    with pytest.raises(ValueError, match="the world leaves 2 places 2 m apart clear of its roofs and walls"):
        homes((0.0, 0.0), 3, small)
