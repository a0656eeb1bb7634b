"""The flight session beyond the happy path: `fly`, the pilot's mission commands, the geofence,
the energy bookkeeping, and the flight log read back with CRC checks."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import time

import numpy as np
from mcap.reader import make_reader
from tests.service import MISSION5, RIDE_THROUGH_S, Pilot, follow, is_event, served

from groundstation.mission.energy import EnergyProfile, estimate_mission
from groundstation.mission.model import Mission
from groundstation.session.battery import BatteryMonitor
from groundstation.session.duty_cycle import DutyCycleMeter

SHORT = {"geofence": {"min": [-2.0, -2.0, 0.0], "max": [2.0, 2.0, 2.5]}, "recovery": [0.0, 0.0, 1.0],
         "waypoints": [{"x": 0.6, "y": 0.0, "z": 1.0, "heading_deg": 0.0, "hold_s": 1.0, "speed_mps": 0.4},
                       {"x": 0.0, "y": 0.5, "z": 1.2, "heading_deg": None, "hold_s": 1.0, "speed_mps": 0.4}]}


def test_fly_prints_the_summary_and_writes_a_readable_log(tmp_path):
    path = tmp_path / "short.json"
    path.write_text(json.dumps(SHORT))
    r = subprocess.run([sys.executable, "-m", "groundstation.cli", "fly", str(path), "--log-dir", str(tmp_path / "logs"), "--json",
                        "--link-timeout-s", str(RIDE_THROUGH_S)],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("completed", "waypoints_reached", "max_waypoint_error_m", "flight_time_s", "energy_mAh", "predicted_energy_mAh",
                "faults", "log_file"):
        assert key in out
    assert out["completed"] and out["waypoints_reached"] == 2 and out["faults"] == []
    assert out["max_waypoint_error_m"] <= 0.2  # the acceptance radius, on the estimate
    assert "[landed]" in r.stderr and "pre-flight: needs about" in r.stderr
    counts: dict[str, int] = {}
    with open(out["log_file"], "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for _schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            json.loads(message.data)
        summary = reader.get_summary()
    assert summary is not None and summary.statistics.message_count == sum(counts.values())
    for topic in ("/vehicle/telemetry", "/flight/state", "/flight/setpoint", "/flight/motor_command", "/flight/fault",
                  "/vehicle/battery", "/flight/duty_cycle", "/mission/status", "/session/event", "/link/health"):
        assert counts.get(topic, 0) > 0, topic
    assert counts["/vehicle/telemetry"] >= 90 * out["flight_time_s"]


def test_fly_names_a_bad_mission_field(tmp_path):
    bad = copy.deepcopy(SHORT)
    bad["waypoints"][1]["speed_mps"] = 9.0
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    r = subprocess.run([sys.executable, "-m", "groundstation.cli", "fly", str(path)], capture_output=True, text=True, timeout=60)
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
            p.ok("POST", "/inject/link_cut", json={"duration_s": 0.5})  # a dropout shorter than the link timeout
            seen = follow(ws, lambda m: m["topic"] == "/flight/duty_cycle", 5)
            duty = seen[-1]["data"]
            assert len(duty["on_fraction_1s"]) == 4 and max(duty["on_fraction_10s"]) > 0.5 and max(duty["mean_pwm_1s"]) > 0
            assert p.ok("POST", "/commands/return")["state"] == "returning"
            seen += follow(ws, lambda m: is_event(m, from_state="returning", to_state="landing"), 60)
            seen += follow(ws, lambda m: is_event(m, to_state="landed"), 30)
        st = p.status()
        assert st["mission"]["skipped"] == [3] and [r["waypoint"] for r in st["mission"]["reached"]] == [1, 2, 4]
        # The watchdog stopped the motors for the dropout; the mission rode through it, no fault.
        assert not any(is_event(m, to_state="disconnected") for m in seen) and not st["faults"]


def test_geofence_breach_returns(tmp_path):
    mission = {"geofence": {"min": [-1.0, -1.0, 0.0], "max": [1.3, 1.0, 2.5]}, "recovery": [0.0, 0.0, 1.0],
               "waypoints": [{"x": 0.8, "y": 0.0, "z": 1.2, "heading_deg": 0.0, "hold_s": 60.0, "speed_mps": 0.4}]}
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


def test_battery_monitor_counts_and_thresholds():
    prof = EnergyProfile()
    b = BatteryMonitor(prof)
    b.update(0.0, 3.74, np.zeros(4), 1.0)  # a resting cell at about 26 %
    assert 20.0 < b.charge_pct < 32.0 and b.state == "ok"
    t = 0.0
    while b.state == "ok":
        t += 0.01
        b.update(t, 3.70, np.full(4, 40000), 1.0)
    low_at = b.charge_pct
    assert prof.critical_pct < low_at <= prof.low_pct and b.state == "low"
    full = b.remaining_s()
    b.duty_cap = 0.5
    assert b.remaining_s() > full  # the same draw at half duty lasts longer
    while b.state != "critical":
        t += 0.01
        b.update(t, 3.60, np.full(4, 40000), 1.0)
    assert b.charge_pct <= prof.critical_pct
    used_per_s = 4 * prof.motor_current_full_a * (40000 / 65535) ** 3 + prof.base_current_a
    assert abs(b.used_mAh - used_per_s * t / 3.6) / b.used_mAh < 0.01


def test_battery_monitor_is_not_fooled_by_the_sag_after_a_burst():
    """A full cell under full-power bursts, read a few ticks late as telemetry is: never low."""
    from firmware_bridge.plant import Plant

    plant = Plant(1)
    b = BatteryMonitor()
    lagged = [float(plant.battery.voltage_v[0])] * 3
    lowest = 100.0
    for k in range(3000):
        pwm = np.full(4, 65535 if (k // 50) % 2 else 0)  # 0.5 s at full power, 0.5 s off
        plant.step(pwm[None, :], 0.01)
        lagged.append(float(plant.battery.voltage_v[0]))
        b.update(0.01 * k, lagged.pop(0), pwm, 1.0)
        lowest = min(lowest, b.charge_pct)
    true_pct = 100.0 * float(plant.battery.soc[0])
    assert b.state == "ok" and lowest > true_pct - 10.0, (lowest, true_pct)


def test_duty_cycle_windows():
    d = DutyCycleMeter()
    for k in range(1000):
        d.add(np.array([30000, 0, 30000 if k % 2 else 0, 30000 if k >= 900 else 0]))
    m = d.message(0)
    assert m.on_fraction_1s == (1.0, 0.0, 0.5, 1.0) and m.on_fraction_10s == (1.0, 0.0, 0.5, 0.1)
    assert m.mean_pwm_1s[0] == 30000.0 and m.mean_pwm_10s[3] == 3000.0


def test_energy_estimate_grows_with_the_mission_and_refuses_a_short_battery():
    base = Mission.model_validate(MISSION5)
    longer = copy.deepcopy(MISSION5)
    longer["waypoints"][0]["hold_s"] = 120.0
    e1 = estimate_mission(base, 100.0)
    e2 = estimate_mission(Mission.model_validate(longer), 100.0)
    assert e2.flight_time_s > e1.flight_time_s + 100 and e2.energy_mAh > e1.energy_mAh
    assert e1.feasible and not estimate_mission(base, 22.0).feasible
    assert e1.message.startswith("needs about") and "the battery holds about" in e1.message


def test_executor_reaches_holds_pauses_and_skips_without_a_vehicle():
    from groundstation.mission.executor import MissionExecutor

    m = Mission.model_validate(MISSION5)
    ex = MissionExecutor(m, "x", (0.0, 0.0, 0.0))
    cmd, ev = ex.tick(0.0, (0.0, 0.0, 0.0))
    assert ex.phase == "climbing" and cmd.target == (0.0, 0.0, 1.2) and ev is None
    ex.tick(1.0, (0.0, 0.0, 1.15))
    assert ex.phase == "flying"
    cmd, ev = ex.tick(2.0, (1.0, 0.05, 1.2))
    assert ev == "reached waypoint 1" and ex.phase == "holding" and ex.reached == {0: 0.05}
    ex.pause()
    assert ex.tick(3.0, (1.0, 0.0, 1.2)) == (None, None)
    ex.resume()
    _, ev = ex.tick(3.1, (1.0, 0.0, 1.2))
    assert ev is None  # back at a waypoint already reached: no second arrival
    cmd, _ = ex.tick(6.0, (1.0, 0.0, 1.2))  # hold (2 s) over: on to waypoint 2
    assert ex.leg == 1 and cmd.target == (1.0, 1.0, 1.5) and cmd.yaw_rad == math.radians(90.0)
    ex.skip()
    assert ex.leg == 2 and ex.skipped == [1]
    cmd, _ = ex.tick(7.0, (0.5, 0.5, 1.3))
    assert cmd.yaw_rad is None and cmd.speed_mps == 0.5  # free heading
    ex.skip(), ex.skip()
    assert ex.leg == 4 and ex.tick(8.0, (0.0, 0.0, 1.0))[1] == "reached waypoint 5"
    ex.tick(11.5, (0.0, 0.0, 1.0))
    assert ex.done and ex.target() is None


def test_every_session_state_is_reachable_and_every_transition_leads_somewhere_known():
    from groundstation.session.states import TRANSITIONS, SessionState

    seen, todo = {SessionState.DISCONNECTED}, [SessionState.DISCONNECTED]
    while todo:
        for nxt in TRANSITIONS[todo.pop()]:
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    assert seen == set(SessionState) == set(TRANSITIONS)
