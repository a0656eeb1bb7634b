"""The planned separation between vehicles: a mission's track passes its waypoints and lands in
about the time the energy estimate gives it, and two tracks conflict where and when they come
closer than the separation, not where the same paths are flown at different times."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from groundstation.core.config import BALLOON_DIAMETER_M
from groundstation.core.mission.energy import estimate_mission
from groundstation.core.mission.model import Mission
from groundstation.core.mission.separation import first_conflict, held, min_separation_m, planned

MIN_M = min_separation_m(BALLOON_DIAMETER_M)


def _mission(*points: tuple[float, float, float], hold_s: float = 1.0, first_hold_s: float | None = None) -> Mission:
    wps: list[dict[str, Any]] = [{"x": x, "y": y, "z": z, "hold_s": hold_s, "speed_mps": 0.5} for x, y, z in points]
    if first_hold_s is not None:
        wps[0]["hold_s"] = first_hold_s
    return Mission.model_validate({"geofence": {"min": [-6.0, -6.0, 0.0], "max": [6.0, 6.0, 3.0]},
                                   "recovery": [0.0, 0.0, 1.0], "waypoints": wps})


def test_a_track_passes_its_waypoints_and_lands_in_the_estimates_time() -> None:
    m = _mission((1.0, 0.0, 1.0), (1.0, 1.0, 1.2), (0.0, 1.0, 1.0))
    track = planned(m, (0.0, 0.0, 0.0))
    for w in m.waypoints:
        assert np.min(np.linalg.norm(track.pos - (w.x, w.y, w.z), axis=1)) < 1e-9
    assert tuple(track.pos[0]) == (0.0, 0.0, 0.0) and tuple(track.pos[-1]) == (0.0, 1.0, 0.0)  # (landed at its end)
    assert np.all(np.diff(track.t_s) >= 0)
    estimate = estimate_mission(m, 100.0, (0.0, 0.0, 0.0)).flight_time_s
    assert abs(track.t_s[-1] / estimate - 1) < 0.25, (track.t_s[-1], estimate)
    later = planned(m, (1.0, 0.0, 1.0), from_leg=1)  # (the rest of it, from where it is)
    assert tuple(later.pos[1]) == (1.0, 1.0, 1.2) and later.t_s[-1] < track.t_s[-1]


def test_a_vehicle_standing_under_the_route_is_a_conflict_named_with_its_place_and_time() -> None:
    m = _mission((1.5, 0.0, 0.8), (0.0, 0.0, 0.8))
    conflict = first_conflict(planned(m, (0.0, 0.0, 0.0)), held((1.5, 0.0, 0.0)), MIN_M)
    assert conflict is not None and conflict.distance_m < MIN_M
    assert conflict.t_s > 0 and math.dist(conflict.b, (1.5, 0.0, 0.0)) == 0.0
    said = conflict.says("b1", "b2", MIN_M)
    assert "b1 and b2" in said and "(1.5, 0.0, 0.0)" in said and f"{MIN_M:.2f} m" in said
    assert first_conflict(planned(m, (0.0, 0.0, 0.0)), held((1.5, 2.0, 0.0)), MIN_M) is None


@pytest.mark.parametrize(("wait_s", "conflict"), [(None, True), (40.0, False)])
def test_crossing_routes_conflict_only_when_flown_at_the_same_time(wait_s: float | None, conflict: bool) -> None:
    across = planned(_mission((4.0, 0.0, 1.0)), (0.0, 0.0, 0.0))
    # (the other starts where it stands, waits there in the air wait_s, then crosses the first's route at x = 2)
    other = planned(_mission((2.0, -2.0, 1.0), (2.0, 2.0, 1.0), first_hold_s=wait_s), (2.0, -2.0, 0.0))
    found = first_conflict(across, other, MIN_M)
    assert (found is not None) == conflict, found
    if found is not None:
        assert abs(found.a[1]) < MIN_M and abs(found.b[0] - 2.0) < 1e-9  # (near where the routes cross)
