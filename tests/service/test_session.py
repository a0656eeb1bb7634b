"""The flight session beyond the happy path, end to end: `fly`, the pilot's mission commands, the
geofence, and the flight log read back with CRC checks. (The state table, failsafes, meters and
the executor have their own in-process tests.)"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders

from groundstation.core.config import LINK_TIMEOUT_S
from tests.missions import MISSION5, SHORT
from tests.stations import Pilot, follow, is_event, served


def test_fly_prints_the_summary_and_writes_a_readable_log(tmp_path):
    path = tmp_path / "short.json"
    path.write_text(json.dumps(SHORT))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "groundstation",
            "fly",
            str(path),
            "--log-dir",
            str(tmp_path / "logs"),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in (
        "completed",
        "waypoints_reached",
        "max_waypoint_error_m",
        "flight_time_s",
        "energy_mAh",
        "predicted_energy_mAh",
        "faults",
        "log_file",
    ):
        assert key in out
    assert out["completed"] and out["waypoints_reached"] == 2 and out["faults"] == []
    assert out["max_waypoint_error_m"] <= 0.2  # the acceptance radius, on the estimate
    assert "[landed]" in r.stderr and "pre-flight: needs about" in r.stderr
    counts: dict[str, int] = {}
    schemas: dict[str, str] = {}
    states: dict[int, tuple[float, float, float]] = {}
    transforms: dict[int, tuple[float, float, float]] = {}
    with open(out["log_file"], "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[ProtobufDecoders()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=["/tf", "/scene", "/camera/thermal/image", "/log"]):
            schemas[channel.topic] = schema.name if schema else ""
            if channel.topic == "/tf":
                t = decoded.translation
                transforms[message.log_time] = (t.x, t.y, t.z)
            elif channel.topic == "/camera/thermal/image":
                assert (decoded.width, decoded.height, decoded.encoding, len(decoded.data)) == (32, 24, "rgb8", 2304)
        for _schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.message_encoding == "json":
                m = json.loads(message.data)
                if channel.topic == "/flight/state":
                    states[message.log_time] = (m["x"], m["y"], m["z"])
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert {"station", "link", "parameters"} <= set(metadata) and "pm.lowVoltage" in metadata["parameters"]
    (mission,) = [v for k, v in metadata.items() if k.startswith("mission ")]  # the flight's file: its mission
    flown = [(w["x"], w["y"], w["z"]) for w in json.loads(mission["mission"])["waypoints"]]
    assert flown == [(w["x"], w["y"], w["z"]) for w in SHORT["waypoints"]]
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(counts.values())
    for topic in (
        "/vehicle/telemetry",
        "/flight/state",
        "/flight/setpoint",
        "/flight/motor_command",
        "/flight/fault",
        "/vehicle/battery",
        "/flight/duty_cycle",
        "/mission/status",
        "/session/event",
        "/link/health",
    ):
        assert counts.get(topic, 0) > 0, topic
    assert counts["/vehicle/telemetry"] >= 90 * out["flight_time_s"]
    assert schemas == {"/tf": "foxglove.FrameTransform", "/scene": "foxglove.SceneUpdate",
                       "/camera/thermal/image": "foxglove.RawImage", "/log": "foxglove.Log"}
    assert transforms == states  # each pose once in our JSON and once as Foxglove's transform, alike


def test_fly_names_a_bad_mission_field(tmp_path):
    bad = copy.deepcopy(SHORT)
    bad["waypoints"][1]["speed_mps"] = 9.0
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    r = subprocess.run(
        [sys.executable, "-m", "groundstation", "fly", str(path)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode != 0 and "waypoints.1.speed_mps" in r.stderr


def test_pause_resume_skip_and_return(tmp_path):
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.ready(MISSION5)
        with p.stream("/session/event,/flight/duty_cycle", rate_hz=10) as ws:
            p.ok("POST", "/commands/start", json={"mission_id": mid})
            follow(ws, lambda m: is_event(m, reason="reached waypoint 1"), 60)
            assert p.ok("POST", "/commands/pause")["state"] == "holding"
            assert p.http.post("/commands/pause").status_code == 409
            assert p.ok("POST", "/commands/resume")["state"] == "mission"
            follow(ws, lambda m: is_event(m, reason="reached waypoint 2"), 60)
            time.sleep(MISSION5["waypoints"][1]["hold_s"] + 0.5)  # held, now on the way to waypoint 3
            p.ok("POST", "/commands/skip")
            follow(ws, lambda m: is_event(m, kind="waypoint") and "skipped to waypoint 4" in m["data"]["reason"], 5)
            follow(ws, lambda m: is_event(m, reason="reached waypoint 4"), 60)
            p.ok("POST", "/inject/link_cut", json={"duration_s": LINK_TIMEOUT_S / 3})  # under the timeout
            seen = follow(ws, lambda m: m["topic"] == "/flight/duty_cycle", 5)
            duty = seen[-1]["data"]
            assert (
                len(duty["on_fraction_1s"]) == 4 and max(duty["on_fraction_10s"]) > 0.5 and max(duty["mean_pwm_1s"]) > 0
            )
            assert p.ok("POST", "/commands/return")["state"] == "returning"
            seen += follow(ws, lambda m: is_event(m, from_state="returning", to_state="landing"), 60)
            seen += follow(ws, lambda m: is_event(m, to_state="landed"), 30)
        st = p.status()
        assert st["mission"]["skipped"] == [3] and [r["waypoint"] for r in st["mission"]["reached"]] == [1, 2, 4]
        # The watchdog stopped the motors for the dropout; the mission rode through it, no fault.
        assert not any(is_event(m, to_state="disconnected") for m in seen) and not st["faults"]


def test_geofence_breach_returns(tmp_path):
    mission = {
        "geofence": {"min": [-1.0, -1.0, 0.0], "max": [1.3, 1.0, 2.5]},
        "recovery": [0.0, 0.0, 1.0],
        "waypoints": [{"x": 0.8, "y": 0.0, "z": 1.2, "heading_deg": 0.0, "hold_s": 60.0, "speed_mps": 0.4}],
    }
    with served(tmp_path) as (url, _):
        p = Pilot(url)
        mid = p.ready(mission)
        with p.stream("/session/event", rate_hz=10) as ws:
            p.ok("POST", "/commands/start", json={"mission_id": mid})
            follow(ws, lambda m: is_event(m, reason="reached waypoint 1"), 60)
            p.ok("POST", "/inject/gust", json={"vx_mps": 4.0, "vy_mps": 0.0, "duration_s": 6.0})
            breach = follow(ws, lambda m: is_event(m, kind="geofence"), 15)[-1]
            assert "x =" in breach["data"]["reason"] and "beyond max 1.3" in breach["data"]["reason"]
            follow(ws, lambda m: is_event(m, from_state="mission", to_state="returning"), 2)
