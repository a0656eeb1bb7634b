"""A fleet on one station (`serve --vehicles 3`): three emulated vehicles, each its own emulator,
link, flight process, lease and logs, flying three missions at once and landing; a mission that
would fly over another vehicle refused before it starts; the routes of an unknown vehicle and of
one whose lease another pilot holds refused by name; one vehicle's flight process killed while the
others fly on; the group commands, each vehicle by its own lease, and STOP ALL."""

from __future__ import annotations

import copy
import json
import math
import os
import signal
import time
from functools import partial
from pathlib import Path
from typing import Any

import httpx
import pytest
from mcap.reader import make_reader

from tests.missions import MISSION5, SHORT
from tests.stations import Pilot, cli, follow, is_event, served, sitl
from tests.waiting import eventually


def _moved(mission: dict[str, Any], dx: float, dy: float, flip: float = 1.0) -> dict[str, Any]:
    """The mission flown from a home at (dx, dy) instead of the origin (`flip` -1: mirrored in y)."""
    m = copy.deepcopy(mission)
    lo, hi = m["geofence"]["min"], m["geofence"]["max"]
    lo[1], hi[1] = sorted((flip * lo[1], flip * hi[1]))
    lo[:2], hi[:2] = [lo[0] + dx, lo[1] + dy], [hi[0] + dx, hi[1] + dy]
    m["recovery"][:2] = [m["recovery"][0] + dx, flip * m["recovery"][1] + dy]
    for wp in m["waypoints"]:
        wp["x"], wp["y"] = wp["x"] + dx, flip * wp["y"] + dy
    return m


def _in(pilot: Pilot, state: str) -> bool:
    return pilot.status()["state"] == state


def _vehicle_of(log: Path) -> dict[str, str]:
    with open(log, "rb") as f:
        return next(m.metadata for m in make_reader(f).iter_metadata() if m.name == "vehicle")


@pytest.mark.alone  # (three emulators and three flight processes: the machine's two cores)
def test_three_vehicles_fly_three_missions_at_once_and_land(tmp_path: Path) -> None:
    with served(tmp_path, "--vehicles", "3", "--sim-thermal", "off") as (url, _):
        fleet = httpx.get(url + "/api/v1/vehicles").json()
        assert [v["id"] for v in fleet] == ["b1", "b2", "b3"]
        assert len({v["colour"] for v in fleet}) == 3
        assert len({v["status"]["link"]["uri"] for v in fleet}) == 3  # (each its own emulator, its own link)
        assert [v["home_m"] for v in fleet] == [[0.0, 0.0], [0.0, 2.0], [0.0, 4.0]]
        pilots = [Pilot(url, f"pilot {v['id']}", vehicle=v["id"]) for v in fleet]
        for p, v in zip(pilots, fleet, strict=True):  # each set down at its home, and estimated there
            assert math.dist(p.truth()["position_m"][:2], v["home_m"]) < 0.01
            assert math.dist(p.status()["position_m"][:2], v["home_m"]) < 0.05

        here = pilots[0].upload(SHORT)  # (its geofence around the origin: b1's home, not b3's)
        checks = [{i["name"]: i for i in p.ok("GET", f"/preflight?mission_id={here}")["items"]} for p in pilots]
        assert checks[0]["geofence"]["ok"] and not checks[2]["geofence"]["ok"]  # (each vehicle's own checklist)
        assert "outside" in checks[2]["geofence"]["detail"], checks[2]["geofence"]
        assert [c["link"]["detail"] for c in checks] == [f"connected to {v['status']['link']['uri']}" for v in fleet]
        missions = [p.ready(_moved(SHORT, *v["home_m"])) for p, v in zip(pilots, fleet, strict=True)]
        over_b2 = copy.deepcopy(SHORT) | {"waypoints": [{"x": 0.0, "y": 2.0, "z": 0.8, "hold_s": 1.0}],
                                          "geofence": {"min": [-2.0, -2.0, 0.0], "max": [2.0, 3.0, 2.5]}}
        refused = pilots[0].http.post("/commands/start", json={"mission_id": pilots[0].upload(over_b2)})
        assert refused.status_code == 422 and "b1 and b2" in refused.json()["detail"], refused.text
        assert pilots[0].status()["state"] == "armed"  # (refused before the session was asked)
        with pilots[1].stream("/flight/state", rate_hz=5) as ws:  # (every message names its vehicle)
            assert {json.loads(ws.recv(timeout=10))["vehicle"] for _ in range(3)} == {"b2"}
        for p, mid in zip(pilots, missions, strict=True):
            assert p.ok("POST", "/commands/start", json={"mission_id": mid})["state"] == "mission"
        together = 0
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            states = [p.status()["state"] for p in pilots]
            together = max(together, sum(s in ("mission", "returning", "landing") for s in states))
            if all(s == "landed" for s in states):
                break
            time.sleep(0.5)
        assert states == ["landed"] * 3, states
        assert together == 3  # (all three in the air at once)
        last = SHORT["waypoints"][-1]
        for p, v in zip(pilots, fleet, strict=True):  # each landed at its own mission's end, in truth
            end = (v["home_m"][0] + last["x"], v["home_m"][1] + last["y"])
            assert math.dist(p.truth()["position_m"][:2], end) <= 0.3, (v["id"], p.truth())
            assert not p.status()["faults"]

        first, other = pilots[0], pilots[1]
        assert first.ok("GET", "/vehicle")["link"]["uri"] == httpx.get(url + "/api/v1/vehicle").json()["link"]["uri"]
        taken = first.http.post(url + "/api/v1/vehicles/b2/lease", json={"pilot": "pilot b1"})
        assert taken.status_code == 409 and "pilot b2" in taken.json()["detail"]  # (b2's lease is held)
        wrong = httpx.post(url + "/api/v1/vehicles/b2/commands/arm",
                           headers={"X-Lease-Id": first.http.headers["X-Lease-Id"]})
        assert wrong.status_code == 403, wrong.text
        unknown = httpx.get(url + "/api/v1/vehicles/b9/vehicle")
        assert unknown.status_code == 404 and "b9" in unknown.json()["detail"], unknown.text
        assert other.status()["state"] == "landed"

    for k, v in enumerate(fleet):  # a flight file per vehicle, in its own directory, naming its vehicle
        logs = tmp_path / "logs" / ("" if k == 0 else v["id"])
        flights = [f for f in logs.glob("*.mcap") if "ground" not in f.name]
        assert flights, sorted(logs.iterdir())
        assert all(_vehicle_of(f)["id"] == v["id"] for f in flights)


@pytest.mark.alone  # (as above)
def test_one_vehicles_flight_process_killed_comes_back_while_the_others_fly_on(tmp_path: Path) -> None:
    with served(tmp_path, "--vehicles", "3", "--sim-thermal", "off") as (url, _):
        fleet = httpx.get(url + "/api/v1/vehicles").json()
        pilots = [Pilot(url, f"pilot {v['id']}", vehicle=v["id"]) for v in fleet]
        # (b1's mirrored, away from b2 in the air between them: the traffic would make it wait for b2)
        homes = [(float(v["home_m"][0]), float(v["home_m"][1])) for v in fleet]
        flying = [(pilots[k], pilots[k].ready(_moved(MISSION5, homes[k][0], homes[k][1], flip)))
                  for k, flip in ((0, -1.0), (2, 1.0))]
        hit = pilots[1]
        hit.wait_calibrated()
        hit.ok("POST", "/commands/arm")
        hit.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        for p, mid in flying:
            p.ok("POST", "/commands/start", json={"mission_id": mid})
        eventually(lambda: hit.status()["position_m"][2] >= 0.8, 20, "b2 up", every_s=0.2)
        flight_file = tmp_path / "data" / "fleet" / "b2" / "run" / "flight.json"
        killed = json.loads(flight_file.read_text())["pid"]
        with hit.stream("/session/event", rate_hz=20) as events:
            killed_ns = time.monotonic_ns()
            os.kill(killed, signal.SIGKILL)
            follow(events, lambda m: is_event(m, to_state="holding")
                   and "found the vehicle in the air" in m["data"]["reason"], 10)
        assert json.loads(flight_file.read_text())["pid"] != killed
        assert hit.status()["state"] == "holding"
        for p, _mid in flying:  # (the others undisturbed: their missions flown whole, no link lost)
            eventually(partial(_in, p, "landed"), 120, "landed", every_s=0.5)
            events = p.ok("GET", "/events?limit=500")
            since = [e for e in events if e["t_ns"] > killed_ns]  # (the same clock: CLOCK_MONOTONIC)
            assert not [e for e in since if "link lost" in e["reason"] or e["kind"] == "station"], since
            assert sum("reached waypoint" in e["reason"] for e in events) == len(MISSION5["waypoints"])
        group = url + "/api/v1/fleet/commands"
        leases = [p.http.headers["X-Lease-Id"] for p in pilots]
        refused = httpx.post(group + "/land", json={"vehicles": ["b2"]}, headers={"X-Lease-Id": leases[0]})
        assert refused.status_code == 409 and refused.json()["results"][0]["status"] == 403  # (b1's lease, not b2's)
        assert httpx.post(group + "/land", json={"vehicles": ["b7"]}).status_code == 404
        landing = httpx.post(group + "/land", json={"vehicles": ["b2"]}, headers={"X-Lease-Id": leases[1]})
        assert landing.status_code == 200, landing.text
        assert landing.json()["results"][0]["state"] == "landing"  # (its lease kept)
        stop_all = httpx.post(group + "/emergency_stop", headers={"X-Lease-Id": ",".join(leases)})
        assert stop_all.status_code == 200, stop_all.text
        assert [r["vehicle"] for r in stop_all.json()["results"]] == ["b1", "b2", "b3"]
        assert all(p.status()["state"] == "emergency_stopped" for p in pilots)


@pytest.mark.alone  # (as above)
def test_a_vehicle_on_a_mission_waits_for_one_that_took_off_into_its_way(tmp_path: Path) -> None:
    """b2's mission passes 0.9 m from b1's home at 1 m up: clear while b1 stands on the floor (its
    start is allowed), not once b1 has taken off there; b2 waits, then goes on when b1 has landed."""
    with served(tmp_path, "--vehicles", "2", "--sim-thermal", "off") as (url, _):
        b1, b2 = (Pilot(url, f"pilot {v}", vehicle=v) for v in ("b1", "b2"))
        past_b1 = {"name": "past b1", "geofence": {"min": [-2.0, -1.0, 0.0], "max": [2.0, 3.0, 2.5]},
                   "recovery": [0.0, 2.0, 1.0],
                   "waypoints": [{"x": 0.0, "y": 2.0, "z": 1.0, "hold_s": 12.0, "speed_mps": 0.4},
                                 {"x": 0.0, "y": 0.9, "z": 1.0, "hold_s": 1.0, "speed_mps": 0.4},
                                 {"x": 0.0, "y": 2.0, "z": 1.0, "hold_s": 0.0, "speed_mps": 0.4}]}
        mid = b2.ready(past_b1)
        assert b2.ok("POST", "/commands/start", json={"mission_id": mid})["state"] == "mission"
        b1.wait_calibrated()
        b1.ok("POST", "/commands/arm")
        b1.ok("POST", "/commands/takeoff", json={"height_m": 1.0})  # (into b2's way, after its start)
        closest = math.inf

        def waiting() -> bool:
            nonlocal closest
            closest = min(closest, math.dist(b1.truth()["position_m"], b2.truth()["position_m"]))
            return any(e["kind"] == "traffic" and "waiting for b1" in e["reason"] for e in b2.ok("GET", "/events"))

        eventually(waiting, 40, "b2 waiting for b1", every_s=0.2)
        assert b2.status()["state"] == "holding"
        for _ in range(10):  # (and stays away while b1 holds there)
            waiting()
            time.sleep(0.3)
        b1.ok("POST", "/commands/land")
        eventually(lambda: any(e["kind"] == "traffic" and "b1 has passed" in e["reason"]
                               for e in b2.ok("GET", "/events")), 30, "b2 going on", every_s=0.2)
        eventually(partial(_in, b2, "landed"), 60, "b2's mission flown", every_s=0.5)
        reached = [e["reason"] for e in b2.ok("GET", "/events?limit=500") if "reached waypoint" in e["reason"]]
        assert len(reached) == 3, reached
        assert closest >= 1.0, closest  # (the separation, in truth, 1.01 m less what the estimates err)


@pytest.mark.parametrize(("args", "named"), [(("--vehicles", "9"), "1..8"), (("--vehicles", "0"), "1..8"),
                                             (("--vehicles", "2", "--link", "radio://0/80/250K"), "radio://0/80/250K"),
                                             (("--shared-radio",), "--vehicles 2 or more"),
                                             (("--vehicles", "5", "--shared-radio"), "at most 4 share one"),
                                             (("--link", "radio://0/80/2M/E7E7E7E7E1", "--link",
                                               "radio://0/80/2M/e7e7e7e7e1"), "b1 and b2 are given the same vehicle"),
                                             (("--link", "radio://0/80/2M/E7E7E7E7E1", "--link",
                                               "radio://0/90/2M/E7E7E7E7E2"), "on different channels"),
                                             (("--link", "sim", "--link", "radio://0/80/2M"), "--link sim with other"),
                                             (tuple(a for k in range(5) for a in ("--link", f"radio://0/80/2M/E7E7E7E7E{k}")),
                                              "at most 4 share one"),
                                             (("--vehicles", "3", "--link", "radio://0/80/2M/E7E7E7E7E1", "--link",
                                               "radio://0/80/2M/E7E7E7E7E2"), "--vehicles 3 with 2 links"),
                                             (("--vehicles", "2", "--pilot-lost", "b3=land"), "b1..b2, not b3"),
                                             (("--pilot-lost", "b2=fly"), "the action is one of hold"),
                                             (("--pilot-lost", "x=land"), "a vehicle is named b1, b2")])
def test_a_fleet_the_station_cannot_fly_is_refused_by_name_before_anything_starts(tmp_path: Path, args, named) -> None:
    done = cli("serve", "--port", "0", "--data-dir", str(tmp_path), *args)
    assert done.returncode != 0 and named in done.stderr, done.stderr
    assert not (tmp_path / "run").exists()  # (no vehicle started)


def _thermal(pilot: Pilot, seconds: float) -> tuple[float, int]:
    """The thermal frames a vehicle's stream brings a second, and the frames lost meanwhile."""
    with pilot.stream("/camera/thermal", rate_hz=50.0) as ws:
        frames: list[dict[str, Any]] = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                frames.append(json.loads(ws.recv(timeout=1.0))["data"])
            except TimeoutError:
                continue
    lost = frames[-1]["dropped"] - frames[0]["dropped"] if frames else 0
    return len({f["frame_id"] for f in frames}) / seconds, lost


@pytest.mark.alone  # (three emulators and three flight processes, their thermal cameras on)
def test_three_vehicles_on_one_radio_fit_it_with_their_thermal_rate_lowered_and_overflow_it_without(
        tmp_path: Path) -> None:
    """`--shared-radio`: the emulated radio gives each a third of its 250 kbps; the station plans
    the thermal cameras' rate to fit (one frame in 2), says so, and the vehicles fly within it; with
    the cameras put back to every frame, the radio's backlog fills: commands a quarter second late,
    most thermal frames lost, as on a real saturated radio."""
    with served(tmp_path, "--vehicles", "3", "--shared-radio") as (url, _):
        fleet = httpx.get(url + "/api/v1/vehicles").json()
        radio = fleet[0]["radio"]
        assert radio["vehicles"] == ["b1", "b2", "b3"] and radio["thermal_every"] == 2
        assert radio["planned_share"] <= 0.9 and all(v["radio"] == radio for v in fleet[1:])
        said = "b1, b2, b3 share one radio: 114 % of its 250 kbps at full rates; each thermal camera lowered to " \
               "one frame in 2 (2 Hz): 85 %"
        assert said in (tmp_path / "serve.stderr").read_text()
        pilots = [Pilot(url, "alice", vehicle=v["id"]) for v in fleet]
        for p in pilots:
            assert [x["value"] for x in p.ok("GET", "/params") if x["name"] == "beavis.thermEvery"] == [2]
            assert any(e["reason"] == said for e in p.ok("GET", "/events"))
        rate, lost = _thermal(pilots[1], 6.0)
        assert 1.5 <= rate <= 2.5 and lost == 0, (rate, lost)
        taken = httpx.get(url + "/api/v1/vehicles").json()[0]["radio"]["share"]
        assert 0.7 < taken <= 0.9, taken
        assert all(p.ok("GET", "/link")["rtt_ms"] < 60.0 for p in pilots)
        for p in pilots:  # (every camera at its full rate: more than the radio carries)
            p.ok("PUT", "/params/beavis.thermEvery", json={"value": 1})
        time.sleep(2.0)
        rate, _ = _thermal(pilots[1], 6.0)
        assert rate < 1.5, rate  # (the camera's 4 frames a second, most of them lost to the radio)
        assert all(p.ok("GET", "/link")["rtt_ms"] > 150.0 for p in pilots)  # (its backlog full: commands late)


def test_one_vehicle_is_flown_and_no_other_given_more_than_one_link() -> None:
    done = cli("fly", "mission.json", "--link", "radio://0/80/2M/E7E7E7E7E1", "--link", "radio://0/80/2M/E7E7E7E7E2")
    assert done.returncode != 0 and "fly flies one vehicle: give --link once, not 2 times" in done.stderr, done.stderr


@pytest.mark.alone  # (two emulators and two flight processes)
def test_two_real_vehicles_one_link_each_fly_as_a_fleet_each_with_its_own_pilot_lost_action(tmp_path: Path) -> None:
    """`--link URI` given twice: two vehicles reached as real ones are (here, two emulators started
    on their own, each on its own UDP port), each b1, b2 in the order given, each its own flight
    process, lease and logs; a command goes to its vehicle alone; and when the pilot's page goes,
    each does its own pilot-lost action (`--pilot-lost hold --pilot-lost b2=land`)."""
    with sitl("--home", "0,0") as one, sitl("--home", "0,2", "--seed", "1") as two:
        with served(tmp_path, "--link", one.uri, "--link", two.uri, "--sim-thermal", "off", "--pilot-lost", "hold",
                    "--pilot-lost", "b2=land") as (url, _):
            fleet = httpx.get(url + "/api/v1/vehicles").json()
            assert [(v["id"], v["status"]["link"]["uri"]) for v in fleet] == [("b1", one.uri), ("b2", two.uri)]
            assert all(v["radio"] is None and v["status"]["link"]["connected"] for v in fleet)  # (no radio shared)
            assert not fleet[0]["status"]["emulated"] and not fleet[1]["status"]["emulated"]
            assert [v["pilot_lost"] for v in fleet] == ["hold", "land"]
            pilots = [Pilot(url, "alice", vehicle=v) for v in ("b1", "b2")]
            for p in reversed(pilots):  # (b2 first: its commands go to b2 alone)
                p.wait_calibrated()
                p.ok("POST", "/commands/arm")
                p.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
                assert p is pilots[0] or _in(pilots[0], "disarmed")
            eventually(lambda: all(_in(p, "holding") for p in pilots), 30, "both in the air", every_s=0.3)
            with pilots[0].stream("/session/event") as b1_events, pilots[1].stream("/session/event") as b2_events:
                for p in pilots:  # (alice's page closes: each vehicle's leased stream with it)
                    held = p.stream(f"/flight/state&lease_id={p.http.headers['X-Lease-Id']}")
                    held.recv(timeout=10)
                    held.close()
                follow(b2_events, lambda m: is_event(m, to_state="landing")
                       and "pilot alice lost" in m["data"]["reason"], 10)
                follow(b1_events, lambda m: is_event(m, kind="pilot") and "pilot alice lost" in m["data"]["reason"],
                       10)
            assert _in(pilots[0], "holding")  # (b1 holds where it is: its own action)
            eventually(partial(_in, pilots[1], "landed"), 40, "b2 down", every_s=0.5)
    for sub, vehicle in (("", "b1"), ("b2", "b2")):  # (a flight file per vehicle, naming it)
        flights = [f for f in (tmp_path / "logs" / sub).glob("*.mcap") if "ground" not in f.name]
        assert flights and all(_vehicle_of(f)["id"] == vehicle for f in flights), (sub, flights)
