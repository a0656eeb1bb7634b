"""A survey split between vehicles: strips across the transects that together are the polygon,
each cut between two of the whole's transects (no transect flown twice, none left out), of about
equal flying time; each vehicle's part climbing where it stands, going home after, the strips
given in the order the vehicles stand; begun together; and what cannot be split refused by name."""

from __future__ import annotations

import math

import pytest

from groundstation.core.mission.fleet_survey import WAIT, part_missions, split, survey_time_s, synchronised
from groundstation.core.mission.model import Mission, MissionError
from groundstation.core.mission.separation import planned
from groundstation.core.mission.survey import Survey, area_m2, expand

BLOCK = Survey(polygon=[(-4.9, -3.9), (4.9, -3.9), (4.9, 3.9), (-4.9, 3.9)], separation_m=1.5, speed_mps=0.5)
L_SHAPE = Survey(polygon=[(0.0, 0.0), (6.0, 0.0), (6.0, 2.0), (2.0, 2.0), (2.0, 5.0), (0.0, 5.0)], separation_m=0.75)


@pytest.mark.parametrize("survey", [BLOCK, L_SHAPE], ids=["block", "L"])
@pytest.mark.parametrize("k", [2, 3])
def test_the_strips_are_the_polygon_each_flies_its_share_of_the_transects_in_about_equal_time(survey: Survey,
                                                                                                k: int) -> None:
    parts = split(survey, k)
    assert len(parts) == k
    assert sum(abs(area_m2(p.polygon)) for p in parts) == pytest.approx(abs(area_m2(survey.polygon)), rel=1e-3)
    lines = [len({round(a[1] if abs(math.sin(expand(p).heading_rad)) < 0.5 else a[0], 3)
                  for a, _ in expand(p).legs}) for p in parts]
    whole = len({round(a[1] if abs(math.sin(expand(survey).heading_rad)) < 0.5 else a[0], 3)
                 for a, _ in expand(survey).legs})
    assert sum(lines) == whole  # (each transect flown once)
    assert all(p.angle_deg is not None and math.isclose(math.radians(p.angle_deg), expand(survey).heading_rad,
                                                       abs_tol=1e-6) for p in parts)
    times = [survey_time_s(p) for p in parts]
    longest_line = max(survey_time_s(p) / n for p, n in zip(parts, lines, strict=True))
    assert max(times) - min(times) <= 1.5 * longest_line, times  # (equal to within a transect or so)
    assert max(times) < survey_time_s(survey)


def test_each_part_climbs_where_its_vehicle_stands_and_goes_home_in_the_order_they_stand() -> None:
    whole = Mission.model_validate({"name": "block", "geofence": {"min": [-6, -5, 0], "max": [6, 5, 3]},
                                    "recovery": [0, 0, 1], "waypoints": [{"x": 0, "y": 0, "z": 0.8}],
                                    "surveys": [BLOCK.model_dump()], "on_complete": "return"})
    homes = [("b1", (0.0, 0.0)), ("b2", (0.0, 4.0)), ("b3", (2.0, -4.0))]
    parts = part_missions(whole, "w", homes)
    assert [p.part_of.vehicle for p in parts if p.part_of] == ["b3", "b1", "b2"]  # (low side first, as they stand)
    for p in parts:
        assert p.part_of is not None and p.part_of.mission_id == "w" and p.part_of.of == 3
        home = dict(homes)[p.part_of.vehicle]
        assert (p.waypoints[0].x, p.waypoints[0].y) == home and p.recovery[:2] == home
        assert p.on_complete == "return" and p.surveys[0].after_waypoint == 2
        first_leg = expand(p.surveys[0]).legs[0][0]
        assert (p.waypoints[WAIT].x, p.waypoints[WAIT].y) == first_leg and p.waypoints[WAIT].follow_terrain
    here = {v: (x, y, 0.0) for v, (x, y) in homes}
    together = synchronised(parts, here)
    begun = []
    for p in together:
        assert p.part_of is not None
        reach = p.model_copy(update={"surveys": [], "waypoints": p.waypoints[:WAIT + 1], "on_complete": "hold"})
        begun.append(planned(reach, here[p.part_of.vehicle]).t_s[-1])
    assert max(begun) - min(begun) < 0.2  # (each strip begun as the last vehicle reaches its own)
    assert min(p.waypoints[WAIT].hold_s for p in together) == 0.0


def test_what_cannot_be_split_is_refused_by_name() -> None:
    narrow = Survey(polygon=[(0.0, 0.0), (5.0, 0.0), (5.0, 0.3), (0.0, 0.3)], separation_m=0.75)
    with pytest.raises(MissionError, match="1 transect.s. across: too narrow for 2 parts"):
        split(narrow, 2)
    with pytest.raises(MissionError, match="not 0"):
        split(BLOCK, 0)
    u_shape = Survey(polygon=[(0.0, 0.0), (6.0, 0.0), (6.0, 5.0), (4.0, 5.0), (4.0, 2.0), (2.0, 2.0), (2.0, 5.0),
                              (0.0, 5.0)], separation_m=0.75, angle_deg=0.0)
    assert len(split(u_shape, 2)) == 2  # (the upper strip a U: still one piece)
    with pytest.raises(MissionError, match="part 3 of the survey is not one piece of the polygon"):
        split(u_shape, 3)  # (the arms alone above the base: two pieces)
    two = Mission.model_validate({"geofence": {"min": [-6, -5, 0], "max": [6, 5, 3]}, "recovery": [0, 0, 1],
                                  "waypoints": [{"x": 0, "y": 0, "z": 0.8}],
                                  "surveys": [BLOCK.model_dump(), BLOCK.model_dump()]})
    with pytest.raises(MissionError, match="one survey item, and this one has 2"):
        part_missions(two, "w", [("b1", (0.0, 0.0)), ("b2", (0.0, 4.0))])
