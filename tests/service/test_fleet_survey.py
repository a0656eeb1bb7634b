"""A fleet survey (`serve --vehicles 3 --world block`): the vehicles set down clear of the block's
roofs, one survey of roofs F and G split between the three by equal flying time, refused while a
vehicle is not armed, then flown at once through the real links, each vehicle going home; the
merged live map on every vehicle's stream, and the three logs mapped into one map whose roofs are
the world's (one vehicle's log alone maps only its strip). A vehicle lost mid-survey leaves its
part unflown, said on the merged map's status, and the fleet summary of the logs says so."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path
from typing import Any

import httpx
import pytest

from protocols.world import block
from tests.stations import Pilot, answer_of, cli, follow, served
from tests.waiting import eventually

F_AND_G: dict[str, Any] = {
    "name": "F and G",
    "geofence": {"min": [-5.5, -4.5, 0.0], "max": [5.5, 4.5, 2.8]},
    "recovery": [0.0, 0.0, 1.0],
    "waypoints": [{"x": 0.0, "y": 0.0, "z": 0.8}],
    "surveys": [{"polygon": [[-1.8, 0.4], [2.6, 0.4], [2.6, 3.8], [-1.8, 3.8]], "separation_m": 0.75,
                 "speed_mps": 0.4, "after_waypoint": 1}],
    "on_complete": "return",
}


def _flights(logs: Path) -> list[Path]:
    return sorted(f for f in logs.glob("*.mcap") if "ground" not in f.name)


def _fleet_summary_served(url: str, flown: list[Path]) -> None:
    """GET /api/v1/fleet/report: each vehicle's newest flight by default, or the logs named."""
    def report(*named: str) -> httpx.Response:
        return answer_of(httpx.get(url + "/api/v1/fleet/report", params=[("log", n) for n in named]))

    page = report()
    assert page.status_code == 200, page.text
    assert "Fleet summary: 3 vehicles" in page.text and "3 of 3 on the ground" in page.text
    assert all(f.name in page.text for f in flown) and "The fleet's thermal map" in page.text
    b3 = report(f"b3:{flown[2].name}")  # (one vehicle's, as a report of three costs the test a minute)
    assert b3.status_code == 200 and "Fleet summary: 1 vehicle<" in b3.text and "1 of 1 on" in b3.text, b3.text
    b1 = f"b1:{flown[0].name}"
    for named, status, says in (((flown[0].name,), 422, "ID:NAME"), ((f"b9:{flown[0].name}",), 404, "no vehicle 'b9'"),
                                (("b2:beavis-19700101-000000-flight.mcap",), 404, "no log"), ((b1, b1), 422, "twice")):
        bad = report(*named)
        assert bad.status_code == status and says in bad.json()["detail"], (named, bad.text)


@pytest.mark.alone  # (three emulators, three flight processes and the live map: the machine's two cores)
@pytest.mark.timeout(600)
def test_three_vehicles_survey_one_block_in_parts_and_its_maps_merge_into_the_worlds_roofs(tmp_path: Path) -> None:
    world = tmp_path / "block.json"
    world.write_text(json.dumps(block().model_dump(mode="json")))
    with served(tmp_path, "--vehicles", "3", "--world", str(world)) as (url, _):
        fleet = httpx.get(url + "/api/v1/vehicles").json()
        assert [v["home_m"] for v in fleet] == [[0.0, 0.0], [0.0, 4.0], [2.0, 0.0]]  # (b2 clear of roof F)
        pilots = {v["id"]: Pilot(url, "alice", vehicle=v["id"]) for v in fleet}
        leases = ",".join(p.http.headers["X-Lease-Id"] for p in pilots.values())
        mid = pilots["b1"].upload(F_AND_G)

        def start(**body: Any) -> httpx.Response:
            return httpx.post(url + "/api/v1/fleet/survey", json={"mission_id": mid, **body},
                              headers={"X-Lease-Id": leases}, timeout=30.0)

        early = start()
        assert early.status_code == 409 and "b1 is disarmed: a part starts armed or holding" in early.json()["detail"]
        assert start(vehicles=["b1", "b1"]).status_code == 422
        stranger = httpx.post(url + "/api/v1/fleet/survey", json={"mission_id": mid}, headers={"X-Lease-Id": "nope"})
        assert stranger.status_code == 403 and "b1" in stranger.json()["detail"]
        for p in pilots.values():
            p.wait_calibrated()
            p.ok("POST", "/commands/arm")
        with pilots["b2"].stream("/survey/status", rate_hz=2.0) as ws:
            r = start()
            assert r.status_code == 200, r.text
            run = r.json()
            parts = {p["vehicle"]: p for p in run["parts"]}
            assert sorted(parts) == ["b1", "b2", "b3"] and all(p["started"] for p in parts.values())
            assert [parts[v]["part"] for v in ("b1", "b3", "b2")] == [1, 2, 3]  # (in the order they stand in y)
            times = [p["survey_time_s"] for p in parts.values()]
            assert max(times) - min(times) < 0.25 * max(times), times  # (equal flying time, to a transect)
            missions = {v: pilots[v].ok("GET", f"/missions/{p['mission_id']}") for v, p in parts.items()}
            assert all(m["part_of"]["mission_id"] == run["mission_id"] for m in missions.values())
            assert [missions[v]["recovery"][:2] for v in ("b1", "b2", "b3")] == [[0.0, 0.0], [0.0, 4.0], [2.0, 0.0]]
            merged = follow(ws, lambda m: m["data"]["mission_id"] == run["mission_id"] and m["data"]["frames"] > 50,
                            120.0)[-1]["data"]  # (b2's stream: the whole's map, built from every vehicle's frames)
            assert merged["surveyed_m2"] == pytest.approx(4.4 * 3.4, rel=0.05)
        eventually(lambda: all(p.status()["state"] == "landed" for p in pilots.values()), 300.0,
                   "every vehicle home and landed")
        logs = [tmp_path / "logs" / sub for sub in ("", "b2", "b3")]
        flown = [_flights(d)[-1] for d in logs]
        _fleet_summary_served(url, flown)
    out = tmp_path / "map"
    mapped = cli("survey", "map", *map(str, flown), "--world", str(world), "-o", str(out))
    assert mapped.returncode == 0, mapped.stderr
    summary = json.loads(mapped.stdout)
    assert len(summary["logs"]) == 3 and summary["coverage_pct"] >= 95.0, summary["coverage_pct"]
    found = {m["name"]: m for m in summary["world_roofs"] if m["found"] is not None}
    assert set(found) == {"F", "G"}, summary["world_roofs"]
    assert all(abs(m["area_error_pct"]) < 20.0 for m in found.values()), found
    one = cli("survey", "map", str(flown[0]), "--world", str(world), "-o", str(tmp_path / "b1-alone"))
    assert one.returncode == 0, one.stderr
    assert json.loads(one.stdout)["surveyed_m2"] < 0.5 * summary["surveyed_m2"]  # (b1's strip, a third)


@pytest.mark.alone  # (two emulators, two flight processes and the live map)
@pytest.mark.timeout(600)
def test_a_vehicle_lost_mid_survey_leaves_its_part_unflown_on_the_map_and_in_the_summary(tmp_path: Path) -> None:
    world = tmp_path / "block.json"
    world.write_text(json.dumps(block().model_dump(mode="json")))
    with served(tmp_path, "--vehicles", "2", "--world", str(world)) as (url, _):
        pilots = {v: Pilot(url, "alice", vehicle=v) for v in ("b1", "b2")}
        leases = ",".join(p.http.headers["X-Lease-Id"] for p in pilots.values())
        mid = pilots["b1"].upload(F_AND_G)
        for p in pilots.values():
            p.wait_calibrated()
            p.ok("POST", "/commands/arm")
        r = httpx.post(url + "/api/v1/fleet/survey", json={"mission_id": mid}, headers={"X-Lease-Id": leases},
                       timeout=30.0)
        assert r.status_code == 200, r.text
        whole = r.json()["mission_id"]

        def on_its_way_out() -> bool:
            """b2 a third of the way from above its home (0, 4) to its strip's first corner
            (-1.8, 2.31), its route's leg 1, 1.5 m from b1's nearest transect (y 1.89): lost there,
            it is out of b1's way, and its whole strip is unflown. (Lost on its last transect, it
            would leave nothing unflown: the footprint from the one before reaches the polygon's edge.)"""
            st = pilots["b2"].status()
            return st["mission"] is not None and st["mission"]["leg"] == 1 and st["position_m"][0] < -0.6

        eventually(on_its_way_out, 200.0, "b2 on its way out to its strip", every_s=0.1)
        assert pilots["b2"].status()["state"] == "mission"
        vehicle = json.loads((tmp_path / "data" / "fleet" / "b2" / "run" / "vehicle.json").read_text())
        os.kill(vehicle["pid"], signal.SIGKILL)  # (b2 gone: its battery out, or out of the radio's reach)
        with pilots["b1"].stream("/survey/status", rate_hz=2.0) as ws:
            said = follow(ws, lambda m: m["data"]["unflown"] == ["b2"], 30.0)[-1]["data"]
        assert said["mission_id"] == whole
        eventually(lambda: pilots["b2"].status()["state"] == "disconnected", 10.0, "b2 lost")
        try:
            eventually(lambda: pilots["b1"].status()["state"] == "landed", 300.0, "b1's part flown and home")
        except AssertionError:
            raise AssertionError([(e["kind"], e["reason"]) for e in pilots["b1"].ok("GET", "/events?limit=60")]
                                 + [pilots["b1"].status()]) from None
        with pilots["b1"].stream("/survey/status", rate_hz=2.0) as ws:
            last = json.loads(ws.recv(timeout=10))["data"]
        assert last["unflown"] == ["b2"] and last["coverage_pct"] < 97.0, last  # (b1 finished: never named)
    flown = [_flights(tmp_path / "logs" / sub)[-1] for sub in ("", "b2")]
    made = cli("logs", "report", *map(str, flown))
    assert made.returncode == 0, made.stderr
    page = Path(made.stdout.strip()).read_text()
    assert Path(made.stdout.strip()) == flown[0].with_name(flown[0].stem + ".fleet.html")
    assert "Fleet summary: 2 vehicles" in page and "1 of 2 on the ground" in page
    assert "part 1 of 2 of fleet survey" in page and "part 2 of 2 of fleet survey" in page
    assert "The flights of b2 did not end on the ground" in page and page.count('src="data:image/png;base64,') == 2
    again = cli("logs", "report", *map(str, flown))
    assert again.returncode != 0 and "exists already" in again.stderr  # (nothing overwritten)
