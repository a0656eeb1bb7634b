"""People tracking on the station: the detector on rendered frames at the distances a walk spans,
the tracker keeping its target through missed frames and never swapping it for a larger
passer-by, and the follow law's geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_bridge.front_camera import FrontCamera
from firmware_bridge.people import Person, Walk, person_like
from groundstation.core.tracking.detector import Detection, HogDetector, matches, recall
from groundstation.core.tracking.follow import FollowSettings, Pursuit, focal_px, follow
from groundstation.core.tracking.tracker import WHOLE_EVERY, BoxTracker


@pytest.mark.parametrize("distance_m", [1.8, 2.5, 3.2, 4.5, 6.0])
def test_the_detector_finds_rendered_people_at_the_walks_distances(distance_m: float) -> None:
    """Walkers of varied looks, seen from 1 m up: most frames' person found, the box over them."""
    cam, det, rng = FrontCamera(), HogDetector(), np.random.default_rng(4)
    found, people = [], []
    for k in range(8):
        heading = rng.uniform(0, 2 * math.pi)
        walk = Walk(((distance_m - 2 * math.cos(heading), -2 * math.sin(heading)),
                     (distance_m + 2 * math.cos(heading), 2 * math.sin(heading))), 1.0)
        person = person_like(k, walk, rng)
        img, seen = cam.render((0.0, 0.0, 1.0), 0.0, 2.0 + 0.1 * k, [person])
        found.append(det.detect(img, near=seen[0].box))
        people.append([seen[0].box])
    assert recall(found, people) >= 0.6


def _det(cx: float, cy: float, h: float) -> Detection:
    return Detection((cx - h / 4, cy - h / 2, cx + h / 4, cy + h / 2), 1.0)


def test_a_target_is_kept_through_missed_frames_and_never_swapped_for_a_larger_one() -> None:
    tr = BoxTracker()
    for k in range(3):
        tr.update(k / 15, [_det(100 + 3 * k, 160, 150)])
    assert tr.choose_largest() is not None and tr.target_id == 1
    for k in range(3, 12):  # a second of frames with the target missed, a larger person in view
        tr.update(k / 15, [_det(250, 160, 220)] if k % 3 else [])
    assert tr.target_id == 1 and tr.target is not None
    expected = tr.expected(12 / 15)
    assert expected is not None and 100 + 3 * 11 - 15 < (expected[0] + expected[2]) / 2 < 100 + 3 * 12 + 15
    for k in range(12, 40):  # gone for good: the track goes, and the target with it
        tr.update(k / 15, [_det(250, 160, 220)])
    assert tr.target_id is None
    assert tr.choose_at(250, 160) is not None and tr.target_id not in (None, 1)


def test_one_person_seen_at_two_scales_is_one_track_found_again_after_a_turn() -> None:
    tr = BoxTracker()
    for k in range(3):  # HOG's windows of one person at two scales, too unlike for its suppression to merge
        tr.update(k / 15, [_det(100, 160, 150), _det(104, 140, 80)])
    assert [t.track_id for t in tr.tracks] == [1] and tr.choose_largest() is not None
    tr.update(3 / 15, [_det(100 + 60, 160, 150)])  # the camera turned: the box jumped past any IoU
    assert tr.target is not None and tr.target.last_seen_s == 3 / 15 and len(tr.tracks) == 1
    tr.update(4 / 15, [_det(100 + 60 + 200, 160, 150)])  # a box further than the target's width: someone else
    assert tr.target is not None and tr.target.last_seen_s == 3 / 15 and len(tr.tracks) == 2


def test_the_whole_frame_is_searched_one_frame_in_three_while_the_target_is_seen_and_always_else() -> None:
    tr = BoxTracker()
    assert tr.search(0.0) == (None, True)  # (no target: nothing but the whole frame)
    for k in range(3):
        tr.update(k / 15, [_det(100, 160, 80)])
    tr.choose_largest()
    plan = []
    for k in range(3, 3 + 2 * WHOLE_EVERY):  # each frame as the live tracker takes it: searched, then updated
        plan.append(tr.search(k / 15)[1])
        tr.update(k / 15, [_det(100, 160, 80)])
    assert plan == ([False] * (WHOLE_EVERY - 1) + [True]) * 2
    k = 3 + 2 * WHOLE_EVERY
    for seen in ([], [], [_det(100, 160, 80)]):  # the target missed: the whole frame until it is seen again
        plan.append(tr.search(k / 15)[1])
        tr.update(k / 15, seen)
        k += 1
    assert plan[-3:] == [False, True, True] and tr.search(k / 15)[1] is False


def test_the_region_alone_is_searched_round_a_far_target_and_the_whole_frame_finds_the_rest() -> None:
    """A person 5 m away, under HOG's window in the frame as it is, and a passer-by 2.5 m away to
    one side: round the far one's box (the region enlarged) the far one is found, with or without
    the whole frame; the passer-by only with it."""
    cam, det, rng = FrontCamera(), HogDetector(), np.random.default_rng(2)
    far = person_like(1, Walk(((5.0, -0.5), (5.0, 0.5)), 1.0), rng)
    near = person_like(2, Walk(((2.5, 0.9), (2.5, 1.1)), 1.0), rng)
    img, seen = cam.render((0.0, 0.0, 1.0), 0.0, 1.0, [far, near])
    box, other = seen[0].box, seen[1].box
    region, both = det.detect(img, near=box, whole=False), det.detect(img, near=box)
    assert any(matches(d, box) for d in region) and any(matches(d, box) for d in both)
    assert not any(matches(d, other) for d in region) and any(matches(d, other) for d in both)


def test_the_follow_law_faces_climbs_and_closes_in_on_the_box() -> None:
    f, w = focal_px(324), 324
    person_px = f * 1.7 / 5.0  # a 1.7 m person 5 m away
    centred = (162 - person_px / 3, 162 - person_px / 1.5, 162 + person_px / 3, 162 + person_px / 1.5)
    go = follow(centred, w, w, (0.0, 0.0, 1.0, 0.0), FollowSettings(distance_m=2.5))
    assert go.distance_m == pytest.approx(5.0, rel=0.02) and go.yaw_rad == pytest.approx(0.0)
    assert go.target == pytest.approx((2.5, 0.0, 1.0), abs=0.05)
    x0, y0, x1, y1 = centred
    right = (x0 + 60, y0, x1 + 60, y1)
    assert follow(right, w, w, (0.0, 0.0, 1.0, 0.0)).yaw_rad == pytest.approx(-math.atan(60 / f), abs=1e-6)
    high = (x0, y0 - 40, x1, y1 - 40)
    assert follow(high, w, w, (0.0, 0.0, 1.0, 0.0)).target[2] > 1.5


def test_the_heading_leads_a_person_walking_across_the_view() -> None:
    f, w = focal_px(324), 324
    pursuit, pose = Pursuit(FollowSettings(lead_s=0.5)), (0.0, 0.0, 1.0, 0.0)
    go = None
    for k in range(30):  # a person 3 m ahead walking left (+y) at 1 m/s, seen at 10 Hz, the vehicle still
        y = k / 10
        u = 162 - f * y / 3.0  # (left of the centre: +y)
        h = f * 1.7 / math.hypot(3.0, y) / 0.75
        go = pursuit.aim(k / 10, pose, (u - h / 4, 162 - h / 2, u + h / 4, 162 + h / 2), (w, w), True)
    assert go is not None
    bearing, rate = math.atan2(2.9, 3.0), 3.0 / (3.0 ** 2 + 2.9 ** 2)  # where they are, how fast they go round
    assert go.yaw_rad == pytest.approx(bearing + 0.5 * rate, abs=0.02) and go.yaw_rad > bearing + 0.03
    assert Pursuit(FollowSettings()).aim(0.0, pose, (100, 100, 150, 200), (w, w), False) == follow(
        (100, 100, 150, 200), w, w, pose)  # no sighting yet: nothing to lead by


def test_recall_counts_each_detection_for_one_person_only() -> None:
    one = _det(100, 160, 150)
    people = [(75.0, 100.0, 125.0, 215.0), (80.0, 100.0, 130.0, 215.0)]
    assert all(matches(one, p) for p in people)
    assert recall([[one]], [people]) == 0.5 and math.isnan(recall([], []))
    assert Person(1, Walk(((0.0, 0.0),), 0.0)).height_m == 1.75
