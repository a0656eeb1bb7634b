"""The service end to end: `beavis-gs serve` with the emulated vehicle over UDP, driven over REST
and followed over the WebSocket, as a pilot's browser would."""

from __future__ import annotations

import copy
import math
import re
import statistics
import time

import pytest

from tests.missions import MISSION5
from tests.stations import Pilot, dist_xy, follow, is_event, served


def test_five_waypoint_mission_end_to_end(tmp_path):
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.upload(MISSION5)
        assert p.ok("GET", f"/missions/{mid}")["waypoints"][3]["duty_cap_pct"] == 60.0
        p.wait_calibrated()
        p.ok("POST", "/commands/arm")
        with p.stream("/session/event,/mission/status,/flight/state", rate_hz=20) as ws:
            start = p.ok("POST", "/commands/start", json={"mission_id": mid})
            assert start["state"] == "mission" and start["energy"]["feasible"]
            errors = {}

            def check(msg):
                m = (
                    re.match(r"reached waypoint (\d)", msg["data"].get("reason", ""))
                    if msg["topic"] == "/session/event"
                    else None
                )
                if m:
                    i = int(m.group(1)) - 1
                    wp = MISSION5["waypoints"][i]
                    errors[i] = math.dist(p.truth()["position_m"], (wp["x"], wp["y"], wp["z"]))

            seen = follow(ws, lambda m: is_event(m, to_state="landed"), 150, check)
        assert sorted(errors) == [0, 1, 2, 3, 4], errors
        assert max(errors.values()) <= 0.3, errors  # true position, not the estimate
        assert any(m["topic"] == "/flight/state" for m in seen) and any(m["topic"] == "/mission/status" for m in seen)
        flight = p.status()["flight"]
        est = start["energy"]
        assert abs(flight["flight_time_s"] / est["flight_time_s"] - 1) <= 0.15, (flight, est)
        assert abs(flight["energy_mAh"] / est["energy_mAh"] - 1) <= 0.15, (flight, est)
        assert not p.status()["faults"]
        logs = p.ok("GET", "/logs")
        assert logs and logs[0]["name"].endswith(".mcap")
        download = p.http.get(f"/logs/{logs[0]['name']}")
        assert download.status_code == 200 and download.content.startswith(b"\x89MCAP0\r\n")
        assert p.http.get("/logs/..%2Fpasswd.mcap").status_code == 404


@pytest.mark.parametrize("recovery", ["spin", "blimp"])
def test_rotor_fault_mid_mission_recovers_and_lands(tmp_path, recovery):
    """Either recovery the mission picks reaches the point on the way down; spinning turns the
    vehicle round and round, the blimp holds a heading."""
    mission = copy.deepcopy(MISSION5)
    mission["recovery"] = [0.5, 0.5, 1.0]
    mission["fault_recovery"] = recovery
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.ready(mission)
        with p.stream("/session/event,/flight/state", rate_hz=5) as ws:
            p.ok("POST", "/commands/start", json={"mission_id": mid})
            follow(ws, lambda m: is_event(m, reason="reached waypoint 2"), 60)
            p.ok("POST", "/inject/motor", json={"motor": 3, "health": 0.0})
            fault = follow(
                ws, lambda m: is_event(m, kind="fault", to_state="mission") and m["data"]["motor"] is not None, 10
            )[-1]
            assert fault["data"]["motor"] == 3
            switch = follow(ws, lambda m: is_event(m, from_state="mission", to_state="fault_recovery"), 5)[-1]
            assert ("spinning" in switch["data"]["reason"]) == (recovery == "spin"), switch
            closest = []  # the true distance to the recovery point, sampled through the recovery
            yaw_rate = []  # the estimated yaw rate while airborne

            def sample(m: dict) -> None:
                if m["topic"] == "/flight/state":
                    closest.append(dist_xy(p.truth()["position_m"], mission["recovery"]))
                    if m["data"]["sep"] > 0.15:
                        yaw_rate.append(abs(m["data"]["wz"]))

            follow(ws, lambda m: is_event(m, from_state="fault_recovery", to_state="landed"), 90, sample)
        st = p.status()
        assert st["state"] == "landed" and st["faults"][0]["motor"] == 3
        # Reached: within the campaign's 0.5 m on the way down (three motors steer a sinking, spinning
        # balloon; where it touches down is the physics-limited part, see docs/BENCHMARKS.md).
        assert min(closest) <= 0.5, closest
        assert dist_xy(p.truth()["position_m"], mission["recovery"]) <= 1.0
        spun = statistics.median(yaw_rate)
        assert spun > 1.2 if recovery == "spin" else spun < 0.8, spun
        p.wait_calibrated()
        r = p.http.post("/commands/arm")  # not again before the motor is checked
        assert r.status_code == 409 and "motor 3" in r.json()["detail"]
        p.ok("POST", "/inject/clear")
        p.ok("POST", "/commands/clear_faults")
        assert p.ok("POST", "/commands/arm")["state"] == "armed"


def test_link_cut_floats_then_holds_until_the_pilot_resumes(tmp_path):
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.ready(MISSION5)
        with p.stream("/session/event", rate_hz=10) as ws:
            p.ok("POST", "/commands/start", json={"mission_id": mid})
            follow(ws, lambda m: is_event(m, reason="reached waypoint 1"), 60)
            p.ok("POST", "/inject/link_cut", json={"duration_s": 3.0})  # longer than --resume-after-loss-s
            follow(ws, lambda m: is_event(m, to_state="disconnected"), 3)
            time.sleep(0.2)
            assert p.status()["state"] == "disconnected" and not p.status()["link"]["connected"]
            assert not p.ok("GET", "/link")["connected"]  # link health says so too, not a second later
            assert p.truth()["pwm"] == [0, 0, 0, 0]  # the vehicle's watchdog stopped the motors: it floats
            follow(ws, lambda m: is_event(m, from_state="disconnected", to_state="holding"), 6)
            time.sleep(3.0)
            st = p.status()
            assert st["state"] == "holding" and st["mission"]["phase"] == "paused"  # never resumes by itself
            assert any(v > 0 for v in p.truth()["pwm"])  # holding again, under control
            p.ok("POST", "/commands/resume")
            follow(ws, lambda m: is_event(m, reason="reached waypoint 2"), 60)
            p.ok("POST", "/inject/link_cut", json={"duration_s": 0.8})  # shorter: the mission goes on by itself
            follow(ws, lambda m: is_event(m, to_state="disconnected"), 3)
            follow(ws, lambda m: is_event(m, from_state="holding", to_state="mission", by="auto"), 8)
            follow(ws, lambda m: is_event(m, reason="reached waypoint 3"), 60)


def test_low_charge_returns_and_lands_by_itself(tmp_path):
    with served(tmp_path, "--sim-battery-pct", "23") as (url, _):
        p = Pilot(url)
        mid = p.ready(MISSION5)
        refused = p.http.post("/commands/start", json={"mission_id": mid})
        assert refused.status_code == 409 and "energy" in refused.json()["detail"]
        with p.stream("/session/event", rate_hz=10) as ws:
            p.ok("POST", "/commands/start", json={"mission_id": mid, "override_energy": True})
            follow(ws, lambda m: is_event(m, kind="battery"), 120)
            follow(ws, lambda m: is_event(m, to_state="returning"), 2)
            follow(ws, lambda m: is_event(m, to_state="landed"), 90)
        st = p.status()
        assert st["battery"]["state"] in ("low", "critical")
        assert dist_xy(p.truth()["position_m"], MISSION5["recovery"]) <= 0.5
        assert not p.truth()["armed"]


def test_critical_charge_lands_where_it_is_and_disarms(tmp_path):
    mission = copy.deepcopy(MISSION5)
    mission["recovery"] = [2.5, 0.0, 1.0]  # far enough that the charge runs out on the way
    with served(tmp_path, "--sim-battery-pct", "9") as (url, _):
        p = Pilot(url)
        mid = p.ready(mission)
        with p.stream("/session/event", rate_hz=10) as ws:
            p.ok("POST", "/commands/start", json={"mission_id": mid, "override_energy": True})
            follow(ws, lambda m: is_event(m, to_state="returning"), 30)  # low at once
            follow(ws, lambda m: is_event(m, kind="battery") and "critical" in m["data"]["reason"], 60)
            follow(ws, lambda m: is_event(m, to_state="landing", reason="battery critical: landing here"), 2)
            follow(ws, lambda m: is_event(m, to_state="landed"), 60)
        assert p.status()["battery"]["state"] == "critical" and not p.truth()["armed"]
        assert dist_xy(p.truth()["position_m"], mission["recovery"]) > 0.5  # it came down where it was
        p.wait_calibrated()
        r = p.http.post("/commands/arm")
        assert r.status_code == 409 and "critical" in r.json()["detail"]
