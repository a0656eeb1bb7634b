"""Missions without a vehicle: the executor on a fake clock (reach, hold, pause, resume, skip), the
pre-flight energy estimate, and the store."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from groundstation.core.mission.energy import estimate_mission
from groundstation.core.mission.executor import MissionExecutor
from groundstation.core.mission.model import Mission, MissionError, parse_mission
from groundstation.core.mission.store import MissionStore
from groundstation.core.mission.survey import MAP_CELLS_MAX, expand, map_cells
from tests.missions import MISSION5, SURVEY_F


def test_energy_estimate_grows_with_the_mission_and_refuses_a_short_battery() -> None:
    base = Mission.model_validate(MISSION5)
    longer = copy.deepcopy(MISSION5)
    longer["waypoints"][0]["hold_s"] = 120.0
    e1 = estimate_mission(base, 100.0)
    e2 = estimate_mission(Mission.model_validate(longer), 100.0)
    assert e2.flight_time_s > e1.flight_time_s + 100 and e2.energy_mAh > e1.energy_mAh
    assert e1.feasible and not estimate_mission(base, 22.0).feasible
    assert e1.message.startswith("needs about") and "the battery holds about" in e1.message


def test_executor_reaches_holds_pauses_and_skips_without_a_vehicle() -> None:
    m = Mission.model_validate(MISSION5)
    ex = MissionExecutor(m, "x", (0.0, 0.0, 0.0))
    cmd, ev = ex.tick(0.0, (0.0, 0.0, 0.0))
    assert cmd is not None and ex.phase == "climbing" and cmd.target == (0.0, 0.0, 1.2) and ev is None
    ex.tick(1.0, (0.0, 0.0, 1.15))
    assert ex.phase == "flying"
    cmd, ev = ex.tick(2.0, (1.0, 0.05, 1.2))
    assert ev == "reached waypoint 1" and ex.phase == "holding" and ex.reached == {0: 0.05}
    ex.pause()
    assert ex.tick(3.0, (1.0, 0.0, 1.2)) == (None, None)
    ex.resume()
    _, ev = ex.tick(3.1, (1.0, 0.0, 1.2))
    assert ev is None  # back at a waypoint already reached: no second arrival
    cmd, _ = ex.tick(6.0, (1.0, 0.0, 1.2))  # hold (2 s) over: on to waypoint 2
    assert cmd is not None and ex.leg == 1 and cmd.target == (1.0, 1.0, 1.5) and cmd.yaw_rad == math.radians(90.0)
    ex.skip()
    assert ex.leg == 2 and ex.skipped == [1]
    cmd, _ = ex.tick(7.0, (0.5, 0.5, 1.3))
    assert cmd is not None and cmd.yaw_rad is None and cmd.speed_mps == 0.5  # free heading
    ex.skip()
    ex.skip()
    assert ex.leg == 4 and ex.tick(8.0, (0.0, 0.0, 1.0))[1] == "reached waypoint 5"
    ex.tick(11.5, (0.0, 0.0, 1.0))
    assert ex.done and ex.target() is None


def test_a_hold_counts_from_arrival_on_the_missions_own_clock() -> None:
    m = Mission.model_validate(MISSION5)
    ex = MissionExecutor(m, None, (0.0, 0.0, 1.2))
    ex.tick(100.0, (0.0, 0.0, 1.2))  # climbed already: flying to waypoint 1
    ex.tick(101.0, (1.0, 0.0, 1.2))  # arrived at t = 101
    ex.tick(102.9, (1.0, 0.0, 1.2))
    assert ex.leg == 0 and ex.phase == "holding"  # 1.9 s of a 2 s hold
    ex.tick(103.0, (1.0, 0.0, 1.2))
    assert ex.leg == 1 and ex.phase == "flying"


def test_the_store_keeps_what_it_was_given_and_never_reuses_an_id(tmp_path: Path) -> None:
    store = MissionStore(tmp_path)
    m = Mission.model_validate(MISSION5)
    a, b = store.create(m), store.create(m)
    assert a != b and store.get(a) == m
    changed = copy.deepcopy(MISSION5)
    changed["name"] = "changed"
    store.put(a, Mission.model_validate(changed))
    assert store.get(a).name == "changed" and store.get(b).name == "five"
    (tmp_path / f"{b}.json").write_text("{not json")
    listed = {i: (ok, err) for i, ok, err in store.list()}
    assert listed[a][0] is not None and listed[b][0] is None and listed[b][1]
    with pytest.raises(KeyError):
        store.put("0123456789ab", m)
    with pytest.raises(KeyError):
        store.get("../../etc/passwd")


def test_a_bad_mission_file_names_the_field() -> None:
    bad = copy.deepcopy(MISSION5)
    bad["waypoints"][2]["z"] = 7.5
    with pytest.raises(MissionError, match=r"waypoints\.2\.z"):
        parse_mission(json.dumps(bad))


def test_a_survey_is_flown_where_it_comes_at_its_separation_along_its_transects() -> None:
    m = Mission.model_validate({**SURVEY_F, "waypoints": [{"x": 0.0, "y": 0.0, "z": 0.8},
                                                          {"x": 1.0, "y": -1.0, "z": 1.0}]})
    route = m.route()
    legs = expand(m.surveys[0]).legs
    assert route[0] == m.waypoints[0] and route[-1] == m.waypoints[1]  # between the waypoints, as placed
    flown = route[1:-1]
    assert [(w.x, w.y) for w in flown] == [p for leg in legs for p in leg]
    assert all(w.follow_terrain and w.z == 0.75 and w.speed_mps == 0.4 for w in flown)
    assert len({w.heading_deg for w in flown}) == 1  # the camera's rows along the transects, both ways
    first = Mission.model_validate({**SURVEY_F, "surveys": [{**SURVEY_F["surveys"][0], "after_waypoint": 0}]})
    assert first.route()[-1] == first.waypoints[0]


def test_the_energy_check_covers_the_expanded_survey_and_counts_its_frames() -> None:
    m = Mission.model_validate(SURVEY_F)
    alone = Mission.model_validate({**SURVEY_F, "surveys": []})
    with_survey, without = estimate_mission(m, 100.0), estimate_mission(alone, 100.0)
    assert with_survey.frames == len(expand(m.surveys[0]).frames) > 10 and without.frames == 0
    assert with_survey.flight_time_s > without.flight_time_s + m.path_length_m() / 2 / 0.4
    assert f"{with_survey.frames} frames" in with_survey.message


@pytest.mark.parametrize(("change", "where"), [
    ({"polygon": [[0, 0], [1, 1], [1, 0], [0, 1]]}, r"surveys\.0\.polygon: .*crosses itself"),
    ({"polygon": [[0, 0], [1, 0]]}, r"surveys\.0\.polygon: .*at least 3"),
    ({"polygon": [[0, 0], [6, 0], [6, 1]]}, r"surveys\.0\.polygon\.1 \(6\.0, 0\.0\) lies outside the geofence"),
    ({"separation_m": 4.2}, r"surveys\.0\.separation_m: .*less than 4"),
    ({"side_overlap_pct": 86}, r"surveys\.0\.side_overlap_pct: .*85"),
    ({"front_overlap_pct": -1}, r"surveys\.0\.front_overlap_pct"),
    ({"after_waypoint": 3}, r"surveys\.0\.after_waypoint \(3\) is beyond the mission's 1 waypoints"),
])
def test_a_bad_survey_in_a_mission_file_is_refused_naming_the_field(change: dict, where: str) -> None:
    bad = {**SURVEY_F, "surveys": [{**SURVEY_F["surveys"][0], **change}]}
    with pytest.raises(MissionError, match=where):
        parse_mission(json.dumps(bad))


def test_a_survey_whose_map_would_pass_four_million_cells_is_refused_before_it_is_stored() -> None:
    """A 100 m square at 1 cm cells: once stored, its map would have killed the live map's
    thread (GridError) the moment it flew; it is refused as the file is read, naming its size."""
    big = {**SURVEY_F, "geofence": {"min": [-60, -60, 0], "max": [60, 60, 3]},
           "surveys": [{**SURVEY_F["surveys"][0], "polygon": [[-50, -50], [50, -50], [50, 50], [-50, 50]],
                        "cell_m": 0.01}]}
    with pytest.raises(MissionError, match=r"surveys: their map would be \d+ cells of 0\.01 m, more than 4000000"):
        parse_mission(json.dumps(big))
    big["surveys"][0]["cell_m"] = 0.1  # the same survey at 10 cm: about a million cells, taken
    assert map_cells(parse_mission(json.dumps(big)).surveys) <= MAP_CELLS_MAX


def test_over_a_survey_the_executor_holds_the_separation_and_creeps_while_a_step_settles() -> None:
    m = Mission.model_validate(SURVEY_F)
    ex = MissionExecutor(m, None, (0.0, 0.0, 0.0))
    ex.tick(0.0, (0.0, 0.0, 0.8))  # climbed
    ex.tick(0.1, (0.0, 0.0, 0.8))  # at the waypoint; then the survey's first leg
    ex.tick(0.2, (0.0, 0.0, 0.8))
    w = ex.waypoints[ex.leg]
    assert w.follow_terrain and ex.leg == 1
    cmd, _ = ex.tick(0.3, (w.x, w.y, 1.5), sep_m=0.75)  # 1.5 m high, but 0.75 m above a roof: arrived
    assert ex.reached.get(1) is not None and cmd is not None and cmd.follow_terrain
    nxt = ex.waypoints[ex.leg]
    cruising, _ = ex.tick(0.4, (w.x, w.y, 1.5), sep_m=0.74)
    stepping, _ = ex.tick(0.5, (w.x, w.y, 1.5), sep_m=0.35)  # over a roof's edge: 0.4 m short
    assert cruising is not None and stepping is not None
    assert cruising.speed_mps == nxt.speed_mps and stepping.speed_mps == pytest.approx(0.2 * nxt.speed_mps)
