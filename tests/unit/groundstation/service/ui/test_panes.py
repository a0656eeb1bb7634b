"""The cockpit's pure parts: the likely next command, the checklist's lines, the flight numbers and
heading dial, the messages' severity, the whole flight's trail, and the API client's reading of the
API's answers into the API's own models."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from groundstation.core.mission.model import Mission
from groundstation.core.state_table import allowed
from groundstation.service.api.models import CommandOut, LogOut
from groundstation.service.ui.client import Refused, _as
from groundstation.service.ui.cockpit import Now
from groundstation.service.ui.editor import edited
from groundstation.service.ui.panes.commands import checklist, likely_next
from groundstation.service.ui.panes.flight import heading_dial, numbers
from protocols.messages import FlightState, MissionStatus, severity_of
from protocols.states import EventKind, MissionState, SessionState, Severity
from protocols.status import Preflight, PreflightItem


def test_the_likely_next_command_is_always_one_the_state_allows() -> None:
    for state in SessionState:
        table = set(allowed(state))
        for mission_id in (None, "0123456789ab"):
            following = likely_next(state, table, mission_id)
            assert following is None or following in table, (state, following)
    assert likely_next("disarmed", set(allowed(SessionState.DISARMED)), None) == "arm"
    assert likely_next("armed", set(allowed(SessionState.ARMED)), "0123456789ab") == "start_mission"
    assert likely_next("armed", set(allowed(SessionState.ARMED)), None) == "takeoff"


def test_the_checklist_says_each_item_with_why_and_marks_the_red_ones() -> None:
    p = Preflight(ready=False, items=(PreflightItem("link", True, "connected"),
                                      PreflightItem("geofence", False, "the vehicle is outside"),
                                      PreflightItem("thermal_camera", False, "no frame", required=False)))
    lines = checklist(p).split("  \n")
    assert "not ready to arm" in lines[0] and len(lines) == 4
    assert "color:green" in lines[1] and "connected" in lines[1]
    assert "color:red" in lines[2] and "**geofence**" in lines[2] and "outside" in lines[2]
    assert "color:orange" in lines[3] and "thermal camera" in lines[3]  # (advisory: not red)


def test_the_flight_numbers_are_in_si_units_with_sensible_digits() -> None:
    assert numbers(Now()) == "no pose yet"
    fs = FlightState(t_ns=0, x=0.0, y=0.0, z=1.234, vx=0.3, vy=0.4, vz=-0.1, yaw=math.radians(90.0), sep=1.1, mode=1)
    m = MissionStatus(t_ns=0, mission_id="0123456789ab", leg=1, of_legs=3, state=MissionState.FLYING, distance_m=2.345,
                      eta_s=12.4, energy_ok=True, reached=(0.05,))
    text = numbers(Now(flight=fs, mission=m))
    for part in ("height **1.23 m**", "separation **1.10 m**", "speed **0.50 m/s**", "climb **-0.10 m/s**",
                 "heading **90°**", "to waypoint 2 of 3 · **2.35 m** · ETA **12 s**"):
        assert part in text, (part, text)
    assert "waypoint" not in numbers(Now(flight=fs, mission=dataclasses.replace(m, leg=3)))  # (done)


def test_the_heading_dial_turns_its_arrow_with_the_heading() -> None:
    assert "rotate" not in heading_dial(None)
    assert re.search(r"rotate\(-90\.0 ", heading_dial(90.0)) and re.search(r"rotate\(45\.0 ", heading_dial(-45.0))


@pytest.mark.parametrize(("kind", "to_state", "reason", "severity"), [
    ("transition", "disconnected", "link lost", "alarm"), ("transition", "holding", "took off", "info"),
    ("battery", "holding", "battery critical (4.0%)", "alarm"), ("battery", "holding", "battery low", "warning"),
    ("geofence", "holding", "x beyond max", "alarm"), ("recorder", "holding", "disk full", "alarm"),
    ("waypoint", "mission", "waypoint 1 reached", "info"), ("lease", "armed", "bob took over", "info")])
def test_each_event_has_its_severity(kind: str, to_state: str, reason: str, severity: str) -> None:
    assert severity_of(EventKind(kind), SessionState(to_state), reason) == Severity(severity)


def test_an_edit_of_no_mission_starts_one_with_the_defaults_and_leaves_validation_to_the_api() -> None:
    from groundstation.core.mission.model import Waypoint

    far = Waypoint.model_construct(x=9.0, y=0.0, z=1.2)  # outside the new mission's geofence
    m = edited(None, [far])
    assert m.geofence.max == (3.0, 3.0, 3.0) and m.waypoints == [far]  # (not refused here: the API says why)
    with pytest.raises(ValueError, match="outside the geofence"):
        Mission.model_validate(m.model_dump(mode="json"))
    assert edited(m, []).geofence == m.geofence


def test_the_client_reads_the_apis_answers_into_its_models_and_refuses_what_is_not_one() -> None:
    assert _as(CommandOut, {"ok": True, "state": "armed"}).state == "armed"
    logs = _as(list[LogOut], [{"name": "a.mcap", "size_bytes": 3, "modified_unix_s": 1.0}])
    assert logs[0].finished and logs[0].name == "a.mcap"
    p = _as(Preflight, {"ready": True, "items": [{"name": "link", "ok": True, "detail": "up", "extra": 1}]})
    assert p.items == (PreflightItem("link", True, "up"),)  # (a field the API gains is no error)
    with pytest.raises(Refused, match="not a CommandOut"):
        _as(CommandOut, {"ok": "perhaps"})


def test_the_whole_flights_trail_is_drawn_with_at_most_so_many_segments_ending_where_the_vehicle_is() -> None:
    from groundstation.service.ui.scene import trail_segments

    assert trail_segments([], 10) is None and trail_segments([(0.0, 0.0, 0.0)], 10) is None
    pts = [(float(i), 0.0, 1.0) for i in range(1001)]
    few = trail_segments(pts[:5], 10)
    assert few is not None and few.shape == (4, 2, 3)
    many = trail_segments(pts, 100)
    assert many is not None and many.shape[0] <= 100 and tuple(many[-1, 1]) == pts[-1]  # (the newest at the end)
    assert (many[:, 0, 0] < many[:, 1, 0]).all()  # in the flown order


def test_the_worlds_roofs_are_drawn_as_wire_prisms_at_their_heights() -> None:
    from groundstation.service.ui.scene import roof_segments
    from protocols.world import block, outlines

    roofs = outlines(block())
    assert roof_segments(()) is None
    segments = roof_segments(roofs)
    corners = sum(len(r.corners) for r in roofs)
    assert segments is not None and segments.shape == (3 * corners, 2, 3)  # top, foot and upright per corner
    tops = {round(float(z), 3) for z in segments[:, :, 2].ravel()}
    assert tops == {0.0} | {r.height_m for r in roofs}
    assert not hasattr(roofs[0], "leaks")  # (the station is never shown them)
