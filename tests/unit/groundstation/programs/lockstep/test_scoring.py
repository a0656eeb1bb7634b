"""The campaigns' scoring on constructed inputs whose answers are known: the thermal map's
coverage and error, leaks, roof areas with an unfound roof, the altitude step over every trial,
and the tracking errors against the truth with missed frames counted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.core.mapping.roofs import RoofMatch
from groundstation.programs.lockstep.campaigns import thermal, tracking
from groundstation.programs.lockstep.campaigns.altitude_step import over_every
from groundstation.programs.lockstep.tracking_flight import FrameRecord, TrackingFlight


def test_coverage_is_the_polygons_share_imaged_and_the_error_counts_every_imaged_roof_cell() -> None:
    """A 40 x 40 polygon with a 10 x 10 roof at 20 C on 8 C ground; the map saw the left half of
    the polygon (the whole roof among it), right everywhere but 1 C warm on the roof's edge ring."""
    truth = np.full((40, 40), 8.0)
    roof = np.zeros((40, 40), bool)
    roof[10:20, 5:15] = True
    truth[roof] = 20.0
    inside = np.ones((40, 40), bool)
    temp = np.full((40, 40), np.nan)
    temp[:, :20] = truth[:, :20]
    ring = roof.copy()
    ring[11:19, 6:14] = False
    temp[ring] += 1.0
    f = thermal.map_figures(temp, truth, roof, inside)
    assert f["coverage_pct"] == 50.0 and f["roof_coverage_pct"] == 100.0
    assert f["map_rmse_c"] == pytest.approx(math.sqrt(ring.sum() / roof.sum()))  # 36 of 100 cells 1 C off
    assert f["map_rmse_away_from_edges_c"] == 0.0  # (the edge ring is within a footprint of the edge)
    f = thermal.map_figures(np.full((40, 40), np.nan), truth, roof, inside)
    assert f["coverage_pct"] == 0.0 and math.isnan(f["map_rmse_c"])


def test_leaks_are_found_by_regions_near_their_patch_only() -> None:
    leaks = [(0.0, 0.0, 0.15), (2.0, 2.0, 0.15)]
    f = thermal.leak_figures(leaks, [(0.2, -0.2), (0.3, 0.0), (5.0, 5.0)])  # near, too far (0.3 > 0.25), elsewhere
    assert f == {"leaks": 2, "leaks_found": 1, "regions": 3, "regions_on_a_leak": 1}


def test_a_roof_not_found_is_a_100_percent_area_error() -> None:
    matches = [RoofMatch("A", 2.0, 1, 2.2, 10.0), RoofMatch("B", 1.0, 2, 0.95, -5.0),
               RoofMatch("C", 1.5, None, 0.0, None)]
    assert thermal.area_errors_pct(matches) == [10.0, 5.0, 100.0]


def test_the_step_percentiles_count_a_trial_never_back_as_the_slowest() -> None:
    times = np.arange(1.0, 11.0)  # ten trials, 1..10 s
    assert over_every(times, 90) == round(float(np.percentile(times, 90)), 3) == 9.1
    times[-1] = np.nan  # one never back: p90 falls between the 9th and the one not back
    assert over_every(times, 90) is None and over_every(times, 50) == 5.5
    assert over_every(np.full(4, np.nan), 50) is None


def _frame(t: float, detected: float | None, true: float | None) -> FrameRecord:
    return FrameRecord(t, detected, detected, true, true, true is not None, 50.0, None, None)


def test_the_tracking_headline_is_the_truths_with_frames_without_the_person_counted_100_percent() -> None:
    """Ten frames: the detector found the person in eight, 2 % off each time; the true box was
    5 % off in those, and the person was out of the frame in the other two. The paper's measure
    says 2 %; the truth over every frame puts the 90th percentile among the missed frames."""
    frames = [_frame(0.1 * k, 0.02, 0.05) for k in range(8)] + [_frame(0.8, None, None), _frame(0.9, None, None)]
    f = tracking.figures([TrackingFlight(frames, 0, 1.0)])
    assert f["lateral_error_p90_pct"] == 2.0 and f["height_error_p90_pct"] == 2.0
    assert f["lateral_error_truth_p90_pct"] == 100.0
    assert f["missed_frames_pct"] == 20.0 and f["measured_frames_pct"] == 80.0
    assert f["success_pct"] == 0.0  # (in view for 80 % of the walk, under the 90 % that success asks)
    one_out = [_frame(0.1 * k, 0.02, 0.05) for k in range(19)] + [_frame(1.9, None, None)]
    most = tracking.figures([TrackingFlight(one_out, 0, 1.0)])  # one frame in 20 missed: p90 still among the 5 %
    assert most["lateral_error_truth_p90_pct"] == 5.0 and most["missed_frames_pct"] == 5.0
    assert most["success_pct"] == 100.0
    assert tracking.figures([TrackingFlight(one_out, 1, 1.0)])["success_pct"] == 0.0  # (the track lost once)


def test_an_identity_switch_is_a_spell_on_someone_else_counted_once() -> None:
    from groundstation.programs.lockstep.tracking_flight import identity_switches

    assert identity_switches([1, 1, None, 1], 1) == 0
    assert identity_switches([1, 2, 2, None, 2, 1, 1, 2, None], 1) == 2  # two spells on person 2
    assert identity_switches([None, 3, 1], 1) == 1


def test_the_harder_scenes_are_flown_in_turn_and_the_crosser_passes_between() -> None:
    from groundstation.programs.lockstep.scenario import CALIBRATE_S
    from groundstation.programs.lockstep.tracking_flight import CLIMB_S

    names = [tracking.scene_of(i, 0).name for i in range(11)]
    assert names == ["paper", *tracking.SCENES, *tracking.SCENES]
    crossing = tracking.scene_of(2, 0)
    target, crosser = crossing.people
    at = CALIBRATE_S + CLIMB_S + tracking.CROSS_AHEAD_S
    tx, ty, *_ = target.walk.at(at)
    cx, cy, *_ = crosser.walk.at(at)
    assert math.hypot(tx - cx, ty - cy) == pytest.approx(tracking.CROSS_BEHIND_M, abs=1e-6)
    assert math.hypot(cx, cy) < math.hypot(tx, ty)  # (nearer the vehicle's start: in the line of sight)
    hidden = tracking.scene_of(3, 0)
    assert len(hidden.boxes) == 1 and hidden.boxes[0].top_m == tracking.WALL_TOP_M
    dim = tracking.scene_of(5, 0)
    assert dim.light(0.0) == 1.0 and dim.light(1e6) == pytest.approx(0.35)
    assert tracking.scene_of(1, 0).light(1e6) == 1.0
