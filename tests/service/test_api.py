"""The API's contract: property-based requests over the whole OpenAPI schema (schemathesis), bearer
tokens, the pilot lease, mission validation and persistence, and the non-loopback refusal."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from typing import Any

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from schemathesis import GenerationMode
from websockets.exceptions import InvalidStatus

from tests.missions import MISSION5
from tests.stations import SCRIPT, Pilot, served


def test_every_operation_answers_bad_and_random_input_without_a_5xx(tmp_path):
    with served(tmp_path) as (url, _):
        pilot = Pilot(url, "fuzzer")
        pilot.upload(MISSION5)
        schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
        failures: list[str] = []
        seen: set[str] = set()

        def left_out(path: str) -> bool:  # a cut would stall the rest of the run; taking or dropping the lease ends it
            return path.endswith("/inject/link_cut") or path.endswith("/lease")

        def fuzz(of: Any, examples: int) -> None:
            @given(case=st.one_of(of.as_strategy(), of.as_strategy(GenerationMode.NEGATIVE)))
            @settings(max_examples=examples, deadline=None, suppress_health_check=list(HealthCheck), database=None)
            def run(case) -> None:
                if left_out(case.path):
                    return
                seen.add(f"{case.method} {case.path}")
                r = case.call(base_url=url, headers={"X-Lease-Id": pilot.http.headers["X-Lease-Id"]}, timeout=20)
                if r.status_code >= 500:
                    failures.append(f"{case.method} {case.formatted_path} -> {r.status_code} {r.text[:200]}")
                elif r.status_code >= 400:
                    body = r.json()
                    if not body.get("detail"):
                        failures.append(f"{case.method} {case.formatted_path} -> {r.status_code} without a message")

            run()

        ops = {f"{m.upper()} {p}" for p, item in schema.raw_schema["paths"].items() for m in item}
        skipped = {op for op in ops if left_out(op)}
        fuzz(schema, 1500)
        for op in sorted(ops - seen - skipped):  # (random draws over all of them may miss one)
            method, path = op.split(" ", 1)
            fuzz(schema[path][method.lower()], 25)
        assert not failures, failures[:10]
        untouched = ops - seen - skipped
        assert not untouched, f"never exercised: {sorted(untouched)}"


def test_token_lease_and_takeover(tmp_path):
    token = "s3cret-token"
    with served(tmp_path, token=token) as (url, _):
        api = url + "/api/v1"
        assert httpx.get(api + "/vehicle").status_code == 401
        assert httpx.get(api + "/vehicle", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert httpx.post(api + "/commands/arm", headers=SCRIPT).status_code == 401
        assert httpx.get(api + "/vehicle", headers={"Authorization": f"Bearer {token}"}).status_code == 200
        with pytest.raises(InvalidStatus):  # the stream needs the token too
            from websockets.sync.client import connect

            connect(url.replace("http", "ws") + "/api/v1/ws?topics=/flight/state", open_timeout=5).close()

        alice = Pilot(url, "alice", token)
        alice.wait_calibrated()
        bob = httpx.Client(base_url=api, headers={"Authorization": f"Bearer {token}"})
        r = bob.post("/commands/arm")
        assert r.status_code == 403 and "alice" in r.json()["detail"]
        r = bob.post("/lease", json={"pilot": "bob"})
        assert r.status_code == 409 and "takeover" in r.json()["detail"]
        alice.ok("POST", "/commands/arm")
        assert bob.get("/vehicle").json()["state"] == "armed"  # observers see everything
        grant = bob.post("/lease", json={"pilot": "bob", "takeover": True}).json()
        assert grant["pilot"] == "bob"
        r = alice.http.post("/commands/disarm")
        assert r.status_code == 403 and "bob" in r.json()["detail"]
        bob.headers["X-Lease-Id"] = grant["lease_id"]
        assert bob.post("/commands/disarm").status_code == 200
        events = bob.get("/events").json()
        assert any(e["kind"] == "lease" and "alice" in e["reason"] for e in events)
        assert bob.delete("/lease").status_code == 204
        assert bob.get("/lease").json()["held"] is False


def test_illegal_commands_get_409_with_the_reason(tmp_path):
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        r = p.http.post("/commands/takeoff", json={"height_m": 1.0})
        assert r.status_code == 409 and "disarmed" in r.json()["detail"]
        assert p.http.post("/commands/land").status_code == 409
        assert p.http.post("/commands/takeoff", json={"height_m": 9.0}).status_code == 422
        assert p.http.post("/commands/resume").status_code == 409


def test_params_read_and_write_through_the_vehicle(tmp_path):
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        names = {q["name"]: q for q in p.ok("GET", "/params")}
        assert names["pm.lowVoltage"]["writable"] and not names["firmware.revision0"]["writable"]
        assert p.ok("PUT", "/params/pm.lowVoltage", json={"value": 3.25})["value"] == 3.25
        assert p.ok("GET", "/params/pm.lowVoltage")["value"] == 3.25  # confirmed by the vehicle
        r = p.http.put("/params/firmware.revision0", json={"value": 1})
        assert r.status_code == 403 and "read-only" in r.json()["detail"]
        r = p.http.put("/params/beavis.watchdogMs", json={"value": 70000})
        assert r.status_code == 422 and "uint16_t" in r.json()["detail"]
        assert p.http.put("/params/no.such", json={"value": 1}).status_code == 404
        observer = httpx.Client(base_url=url + "/api/v1")
        assert observer.put("/params/pm.lowVoltage", json={"value": 3.3}).status_code == 403


def test_missions_validate_persist_and_round_trip(tmp_path):
    bad = json.loads(json.dumps(MISSION5))
    bad["waypoints"][2]["z"] = 7.5
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        r = p.http.post("/missions", json=bad)
        assert r.status_code == 422 and "waypoints" in json.dumps(r.json()) and "z" in json.dumps(r.json())
        outside = json.loads(json.dumps(MISSION5))
        outside["waypoints"][0]["x"] = 4.0
        r = p.http.post("/missions/import", content=json.dumps(outside))
        assert r.status_code == 422 and "outside the geofence" in r.json()["detail"]
        r = p.http.post("/missions/import", content=b"{not json")
        assert r.status_code == 422 and r.json()["detail"]
        typo = json.loads(json.dumps(MISSION5))
        typo["waypoints"][0]["headng_deg"] = 10
        assert p.http.post("/missions", json=typo).status_code == 422
        r = p.http.post("/missions", json={**MISSION5, "fault_recovery": "parachute"})
        assert r.status_code == 422 and "fault_recovery" in json.dumps(r.json())
        mid = p.upload(MISSION5)
        exported = p.http.get(f"/missions/{mid}/export")
        assert exported.status_code == 200 and "attachment" in exported.headers["content-disposition"]
        again = p.ok("POST", "/missions/import", content=exported.content)
        assert again["id"] != mid and again["mission"] == p.ok("GET", f"/missions/{mid}")
        energy = p.ok("GET", f"/missions/{mid}/energy")
        assert energy["feasible"] and "min" in energy["message"]
    with served(tmp_path) as (url, _):  # a restart keeps them
        ids = {m["id"] for m in Pilot(url).ok("GET", "/missions")}
        assert {mid, again["id"]} <= ids


def test_refuses_a_non_loopback_bind_without_a_token(tmp_path):
    r = subprocess.run([sys.executable, "-m", "groundstation", "serve", "--host", "0.0.0.0", "--port", "0",
                        "--data-dir", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "--token" in r.stderr


def test_ctrl_c_stops_everything_and_finishes_the_log(tmp_path):
    with served(tmp_path, stop=signal.SIGINT) as (url, _):
        Pilot(url).wait_calibrated()
    (log,) = (tmp_path / "logs").glob("*.mcap")
    with open(log, "rb") as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count > 100  # footer and summary written
    assert "Traceback" not in (tmp_path / "serve.stderr").read_text()


def test_a_vehicle_switched_on_after_the_station_is_picked_up(tmp_path):
    import socket
    import time

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with served(tmp_path, "--link", f"udp://127.0.0.1:{port}") as (url, proc):
        p = Pilot(url)
        assert p.status()["state"] in ("disconnected", "connecting")
        r = p.http.post("/commands/arm")
        assert r.status_code == 409
        vehicle = subprocess.Popen([sys.executable, "-m", "groundstation", "sitl", "--udp-port", str(port)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 20
            while p.status()["state"] != "disarmed":
                assert time.monotonic() < deadline, p.status()["state"]
                time.sleep(0.2)
            p.wait_calibrated()
            assert p.ok("POST", "/commands/arm")["state"] == "armed"
        finally:
            vehicle.terminate()
            vehicle.wait(timeout=10)
