"""The survey item: QGroundControl's footprint and spacing formulas for the MLX90640's field of
view, the expansion of convex and concave polygons into transects that cover them, and each
refusal naming its field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from groundstation.core.mission.survey import Survey, SurveyPlan, area_m2, expand, footprint_m, spacing_m, taller_roof

RECT = [(0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)]
U = [(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (2.0, 3.0), (2.0, 1.0), (1.0, 1.0), (1.0, 3.0), (0.0, 3.0)]


def _inside(polygon: list[tuple[float, float]], pts: np.ndarray) -> np.ndarray:
    """Even-odd rule, for the checks (an independent path from the expansion's scanlines)."""
    p = np.asarray(polygon)
    x, y = pts[:, 0], pts[:, 1]
    inside = np.zeros(len(pts), bool)
    for (x0, y0), (x1, y1) in zip(p, np.roll(p, -1, axis=0), strict=True):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def _covered(plan: SurveyPlan, separation_m: float, pts: np.ndarray) -> np.ndarray:
    """Which points some frame's footprint (a rectangle along the transects) holds."""
    front, side = footprint_m(separation_m)
    c, s = math.cos(plan.heading_rad), math.sin(plan.heading_rad)
    seen = np.zeros(len(pts), bool)
    for fx, fy in plan.frames:
        d = pts - (fx, fy)
        along, across = d @ (c, s), d @ (-s, c)
        seen |= (abs(along) <= front / 2) & (abs(across) <= side / 2)
    return seen


def test_the_footprint_and_spacing_are_qgcs_formulas_for_the_cameras_field_of_view() -> None:
    front, side = footprint_m(1.0)
    assert front == pytest.approx(2 * math.tan(math.radians(37.5)))  # (75 degrees along the rows)
    assert side == pytest.approx(2 * math.tan(math.radians(55.0)))  # (110 across them)
    spacing, trigger = spacing_m(Survey(polygon=RECT, separation_m=1.0))  # 70 % both ways
    assert spacing == pytest.approx(0.3 * side) and trigger == pytest.approx(0.3 * front)
    assert footprint_m(0.5) == pytest.approx((front / 2, side / 2))  # (proportional to the separation)


@pytest.mark.parametrize("polygon", [RECT, U, [(0.0, 0.0), (3.0, 1.0), (1.0, 3.0)]], ids=["rectangle", "U", "triangle"])
@pytest.mark.parametrize("angle_deg", [None, 30.0])
def test_a_survey_covers_its_polygon_and_flies_inside_it(polygon: list, angle_deg: float | None) -> None:
    s = Survey(polygon=polygon, separation_m=0.6, angle_deg=angle_deg)
    plan = expand(s)
    rng = np.random.default_rng(0)
    lo, hi = np.min(polygon, axis=0), np.max(polygon, axis=0)
    pts = rng.uniform(lo, hi, size=(4000, 2))
    pts = pts[_inside(polygon, pts)]
    assert _covered(plan, s.separation_m, pts).mean() == 1.0  # every point of the polygon imaged
    mids = np.array([np.add(a, b) / 2 for a, b in plan.legs])
    assert _inside(polygon, mids).all()  # each leg over the polygon, not across a gap
    assert all(math.dist(a, b) > 0 for a, b in plan.legs) and len(plan.frames) >= 2 * len(plan.legs)


def test_the_transects_run_along_the_longest_edge_and_turn_back_each_time() -> None:
    plan = expand(Survey(polygon=RECT, separation_m=0.5))
    assert plan.heading_rad == pytest.approx(0.0)  # the 4 m edges
    ys = sorted({round(a[1], 3) for a, _ in plan.legs})
    assert np.diff(ys) == pytest.approx(plan.spacing_m, abs=1e-3) and len(ys) == math.ceil(2.0 / plan.spacing_m)
    directions = [np.sign(b[0] - a[0]) for a, b in plan.legs]
    assert all(d1 == -d0 for d0, d1 in zip(directions, directions[1:], strict=False))  # back and forth
    tilted = [(math.cos(0.5) * x - math.sin(0.5) * y, math.sin(0.5) * x + math.cos(0.5) * y) for x, y in RECT]
    assert expand(Survey(polygon=tilted, separation_m=0.5)).heading_rad % math.pi == pytest.approx(0.5)


def test_a_concave_polygons_transects_split_where_they_leave_it() -> None:
    plan = expand(Survey(polygon=U, separation_m=0.3, angle_deg=0.0))
    by_line: dict[float, int] = {}
    for a, _ in plan.legs:
        by_line[round(a[1], 3)] = by_line.get(round(a[1], 3), 0) + 1
    assert max(by_line.values()) == 2 and min(by_line.values()) == 1  # the U's arms, then its base
    assert area_m2(U) == pytest.approx(7.0)


@pytest.mark.parametrize("polygon", [
    [*RECT, RECT[0]],  # closed, as GeoJSON and most exporters write it
    [RECT[0], RECT[1], RECT[1], RECT[2], RECT[3]],  # a corner clicked twice
    [RECT[0], RECT[0], *RECT[1:], RECT[0], RECT[0]],
])
def test_a_closed_ring_or_a_repeated_corner_is_the_same_survey(polygon: list[tuple[float, float]]) -> None:
    survey = Survey(polygon=polygon, separation_m=0.5)
    assert survey.polygon == RECT
    assert expand(survey).legs == expand(Survey(polygon=RECT, separation_m=0.5)).legs


@pytest.mark.parametrize(("change", "field", "words"), [
    ({"polygon": [(0, 0), (1, 1), (1, 0), (0, 1)]}, "polygon", "crosses itself"),
    ({"polygon": [(0, 0), (1, 0)]}, "polygon", "at least 3"),
    ({"polygon": [(0, 0), (1, 0), (2, 0)]}, "polygon", "no area"),
    ({"polygon": [(0, 0), (1, 0), (1, 0), (0, 0)]}, "polygon", "2 distinct corners: it needs at least 3"),
    ({"separation_m": 4.5}, "separation_m", "less than 4"),
    ({"side_overlap_pct": 90}, "side_overlap_pct", "less than or equal to 85"),
    ({"front_overlap_pct": -5}, "front_overlap_pct", "greater than or equal to 0"),
    ({"speed_mps": 0}, "speed_mps", "greater than 0"),
    ({"overlap": 70}, "overlap", "Extra inputs"),
])
def test_a_bad_survey_is_refused_naming_its_field(change: dict, field: str, words: str) -> None:
    with pytest.raises(ValidationError) as err:
        Survey.model_validate({"polygon": RECT, **change})
    problem = err.value.errors()[0]
    assert problem["loc"][0] == field and words in problem["msg"], problem


def test_a_survey_below_a_known_roof_near_it_is_refused_with_the_height_it_needs() -> None:
    s = Survey.model_validate({"polygon": RECT, "separation_m": 0.75})
    low = ("low", [(1.0, 0.5), (2.0, 0.5), (2.0, 1.5), (1.0, 1.5)], 0.3)
    tall = ("tall", [(4.2, 0.0), (5.5, 0.0), (5.5, 1.0), (4.2, 1.0)], 1.2)  # 0.2 m beside the polygon
    far = ("far", [(4.5, 0.0), (5.5, 0.0), (5.5, 1.0), (4.5, 1.0)], 3.0)  # 0.5 m off: clear of the balloon
    assert taller_roof(s, [low, far]) is None
    problem = taller_roof(s, [low, tall, far])
    assert problem is not None and "roof tall (1.2 m)" in problem and "survey at 1.40 m or more" in problem
    assert taller_roof(Survey.model_validate({"polygon": RECT, "separation_m": 1.5}), [low, tall]) is None


def test_a_tall_roof_in_a_concave_polygons_notch_is_as_far_as_it_really_is() -> None:
    """The U's notch runs from x = 1 to 2, y = 1 to 3: a tall roof standing in it, clear of the U's
    arms by more than the balloon's radius, is beside no part of the survey (its bounding box
    would have refused it); nearer an arm, or on the U, it is refused."""
    s = Survey.model_validate({"polygon": U, "separation_m": 0.75})
    in_notch = ("notch", [(1.35, 1.5), (1.65, 1.5), (1.65, 2.5), (1.35, 2.5)], 1.2)  # 0.35 m from each arm
    near_arm = ("near", [(1.2, 1.5), (1.65, 1.5), (1.65, 2.5), (1.2, 2.5)], 1.2)  # 0.2 m from the left arm
    on_base = ("base", [(1.2, 0.2), (1.8, 0.2), (1.8, 0.8), (1.2, 0.8)], 1.2)  # inside the U's base
    assert taller_roof(s, [in_notch]) is None
    assert "roof near" in (taller_roof(s, [near_arm]) or "") and "roof base" in (taller_roof(s, [on_base]) or "")
