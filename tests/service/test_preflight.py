"""The pre-flight checklist and the commands each state allows, through a real `serve`: what the
cockpit shows before Arm and which buttons it enables come from the API, and the API holds every
client to them."""

from __future__ import annotations

import time

from groundstation.core.state_table import allowed
from protocols.states import SessionState
from tests.missions import MISSION5
from tests.stations import Pilot, served

ITEMS = ["link", "calibrated", "battery", "motors", "geofence", "energy", "recorder", "disk", "thermal_camera"]


def test_the_checklist_names_a_red_item_refuses_the_arm_and_allows_it_once_fixed(tmp_path) -> None:
    away = {"name": "away", "geofence": {"min": [0.5, 0.5, 0.0], "max": [3.0, 3.0, 3.0]},  # the origin outside
            "recovery": [1.0, 1.0, 1.0], "waypoints": [{"x": 1.5, "y": 1.5, "z": 1.2}, {"x": 2.0, "y": 1.0, "z": 1.2}]}
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.upload(away)
        p.wait_calibrated()
        plain = p.ok("GET", "/preflight")
        assert [i["name"] for i in plain["items"]] == ITEMS and plain["ready"], plain
        assert {i["name"]: i["required"] for i in plain["items"]}["thermal_camera"] is False
        check = p.ok("GET", "/preflight", params={"mission_id": mid})
        red = [i for i in check["items"] if not i["ok"]]
        assert not check["ready"] and [i["name"] for i in red] == ["geofence"] and "outside" in red[0]["detail"]
        r = p.http.post("/commands/arm", params={"mission_id": mid})
        assert r.status_code == 409 and r.json()["detail"].startswith("pre-flight check: geofence:"), r.text
        assert p.status()["state"] == "disarmed"
        p.ok("PUT", f"/missions/{mid}", json=MISSION5)  # the geofence fixed
        assert p.ok("GET", "/preflight", params={"mission_id": mid})["ready"]
        assert p.ok("POST", "/commands/arm", params={"mission_id": mid})["state"] == "armed"


def _expected(state: str, mission: dict | None) -> set[str]:
    no_mission = mission is None or mission["phase"] == "done"
    return {c for c in allowed(SessionState(state)) if not (no_mission and c in ("resume", "skip"))}


def test_the_vehicle_says_which_commands_its_state_allows_through_a_whole_flight(tmp_path) -> None:
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.ready(MISSION5)
        armed = p.status()
        assert armed["state"] == "armed" and set(armed["allowed_commands"]) == _expected("armed", None), armed
        p.ok("POST", "/commands/start", json={"mission_id": mid})
        seen = {"armed"}
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and "landing" not in seen:
            s = p.status()
            assert set(s["allowed_commands"]) == _expected(s["state"], s["mission"]), s
            seen.add(s["state"])
            if s["state"] == "mission" and "holding" not in seen:
                p.ok("POST", "/commands/pause")
            elif s["state"] == "holding":
                p.ok("POST", "/commands/land")
            time.sleep(0.2)
        assert {"armed", "mission", "holding", "landing"} <= seen, seen
