"""The flight recorder: a file per flight, wall-clock log times, chunks closed each second, the
recovery of a killed station's files, and a full disk that stops the recording, not the flight."""


from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

from groundstation.adapters.recorder import Recorder
from groundstation.adapters.recorder.check import LogError, looks_finished, recover, verify
from groundstation.core.bus import Bus
from protocols.messages import Battery, RecorderStatus, SessionEvent
from protocols.states import BatteryState, EventKind, SessionState
from tests.logs import json_messages
from tests.stations import SCRIPT, answer_of, served


def _event(frm: str, to: str) -> SessionEvent:
    return SessionEvent(t_ns=time.monotonic_ns(), from_state=SessionState(frm), to_state=SessionState(to),
                        reason=f"{frm} -> {to}", by="pilot", kind=EventKind.TRANSITION)


def _battery(v: float) -> Battery:
    return Battery(t_ns=time.monotonic_ns(), vbat_v=v, charge_pct=80.0, current_a=0.1, used_mAh=10.0, remaining_s=600.0,
                   state=BatteryState.OK)


def test_a_flight_gets_its_own_file_from_arming_to_touchdown(tmp_path: Path) -> None:
    bus = Bus()
    rec = Recorder(bus, tmp_path, metadata=lambda: {"station": {"version": "test"}})
    wall_before = time.time_ns()
    bus.publish(_battery(4.1))  # on the ground
    bus.publish(_event("disarmed", "armed"))
    bus.publish(_battery(4.0))  # in the flight
    bus.publish(_event("landing", "landed"))
    bus.publish(_battery(3.9))  # on the ground again
    time.sleep(0.5)
    rec.close()
    ground, flight = rec.files
    assert rec.flights == [flight] and "ground" in ground.name and "flight" in flight.name
    on_ground = [m["vbat_v"] for topic, m, _ in json_messages(ground) if topic == Battery.TOPIC]
    in_flight = [(topic, m) for topic, m, _ in json_messages(flight) if topic != RecorderStatus.TOPIC]
    assert on_ground == [4.1, 3.9]
    assert [m.get("to_state", m.get("vbat_v")) for _, m in in_flight] == ["armed", 4.0, "landed"]
    for path in (ground, flight):
        check = verify(path)
        assert check.metadata["station"] == {"version": "test"}
        assert wall_before - 10**9 < (check.start_ns or 0) <= (check.end_ns or 0) < time.time_ns()  # real dates


def test_bad_files_are_named_and_nothing_is_overwritten(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not a log")
    with pytest.raises(LogError, match="not an MCAP file"):
        verify(text)
    with pytest.raises(LogError, match="not an MCAP file"):
        recover(text)
    bus = Bus()
    rec = Recorder(bus, tmp_path)
    bus.publish(_battery(4.0))
    rec.close()
    good = rec.files[0]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(LogError, match="cut.mcap"):
        verify(cut)
    assert not looks_finished(cut) and looks_finished(good)
    taken = tmp_path / "taken.mcap"
    taken.write_bytes(b"mine")
    with pytest.raises(LogError, match="exists already"):
        recover(cut, taken)
    assert taken.read_bytes() == b"mine"
    r = subprocess.run([sys.executable, "-m", "groundstation", "logs", "recover", str(text)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "not an MCAP file" in r.stderr and r.stdout == ""


FULL_DISK = textwrap.dedent("""
    import resource, signal, sys, threading, time
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
    from groundstation.core.bus import Bus
    from groundstation.adapters.recorder import Recorder
    from protocols.messages import Battery, SessionEvent
    bus = Bus()
    events = bus.subscribe(SessionEvent)
    rec = Recorder(bus, sys.argv[1])
    worst = 0.0
    t_end = time.monotonic() + 6.0
    while time.monotonic() < t_end:  # the "control loop": publishes at 100 Hz, never waits
        t0 = time.monotonic()
        for _ in range(20):
            bus.publish(Battery(t_ns=time.monotonic_ns(), vbat_v=4.0, charge_pct=80.0, current_a=0.1, used_mAh=10.0,
                                remaining_s=600.0, state="ok"))
        worst = max(worst, time.monotonic() - t0)
        time.sleep(0.01)
    alarm = [e.reason for e in list(events.queue.queue) if e.kind == "recorder"]
    print(rec.error)
    print(alarm)
    print(worst)
    rec.close()
""")


def test_a_full_disk_stops_the_recording_with_an_alarm_never_the_flight(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-c", FULL_DISK, str(tmp_path)], capture_output=True, text=True,
                       timeout=60, cwd=Path(__file__).resolve().parents[2])
    assert r.returncode == 0, r.stderr[-2000:]
    error, alarm, worst = r.stdout.splitlines()
    assert error.startswith("recording stopped: cannot write beavis-") and "ground.mcap" in error
    assert error in alarm
    assert float(worst) < 0.5  # publishing went on as before (a lenient bound: this is not a benchmark)


def test_any_failure_in_the_writer_stops_recording_out_loud_and_the_status_goes_on(tmp_path: Path) -> None:
    bus = Bus()
    statuses = bus.subscribe(RecorderStatus, depth=100)
    events = bus.subscribe(SessionEvent, depth=100)
    rec = Recorder(bus, tmp_path)

    def broken(msg: Any, wall_ns: int) -> list[tuple[str, Any]]:  # a bug of ours, or a changed library
        raise KeyError("pose")

    rec.view.convert = broken  # type: ignore[method-assign]
    bus.publish(_battery(4.1))
    deadline = time.monotonic() + 5
    while rec.error is None:
        assert time.monotonic() < deadline, "the failure went unnoticed"
        time.sleep(0.05)
    assert rec.error.startswith("recording stopped: KeyError while writing beavis-") and "'pose'" in rec.error
    seen_after: list[RecorderStatus] = []
    while len(seen_after) < 2:  # published on, every second, saying why
        assert time.monotonic() < deadline + 5, "the status stopped"
        got = statuses.get(timeout=3.0)
        if got.error is not None:
            seen_after.append(got)
    assert all(s.error == rec.error and s.file == "" for s in seen_after)
    alarms = [e for e in events.drain() if e.kind == "recorder"]
    assert alarms and alarms[0].reason == rec.error
    rec.close()
    assert verify(rec.files[0]).messages >= 0  # what reached the disk is a readable file


@pytest.mark.timeout(240)
def test_a_station_killed_mid_flight_loses_at_most_a_second(tmp_path: Path) -> None:
    from tests.stations import Pilot

    with served(tmp_path, stop=signal.SIGKILL) as (url, proc):
        p = Pilot(url)
        p.wait_calibrated()
        p.ok("POST", "/commands/arm")
        p.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        time.sleep(6.0)
        killed_ns = time.time_ns()
        os.killpg(proc.pid, signal.SIGKILL)  # the whole station at once: API, recorder, flight process
        proc.wait(timeout=10)
        logs = tmp_path / "logs"
        (flight,) = logs.glob("*-flight.mcap")
        assert not looks_finished(flight)
        before = hashlib.sha256(flight.read_bytes()).hexdigest()
        # The next start says so, lists it and recovers it; it finds the vehicle the killed station
        # left flying (which outlived it, as a real one would), and powers it off when it stops.
        with served(tmp_path) as (url, _):
            by_api = {log["name"]: log["finished"] for log in httpx.get(url + "/api/v1/logs").json()}
            assert by_api[flight.name] is False
            assert httpx.post(f"{url}/api/v1/logs/{flight.name}/recover").status_code == 415  # (as a form could)
            rest = answer_of(httpx.post(f"{url}/api/v1/logs/{flight.name}/recover", headers=SCRIPT))
            assert rest.status_code == 201 and rest.json()["finished"] is True, rest.text
            again = answer_of(httpx.post(f"{url}/api/v1/logs/{flight.name}/recover", headers=SCRIPT))
            assert again.status_code == 409  # never overwritten
    assert "left unfinished" in (tmp_path / "serve.stderr").read_text() and flight.name in (
        tmp_path / "serve.stderr").read_text()
    by_rest = logs / rest.json()["name"]
    assert by_rest == flight.with_name(flight.name.replace(".mcap", ".recovered.mcap"))
    r = subprocess.run([sys.executable, "-m", "groundstation", "logs", "recover", str(flight)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "exists already" in r.stderr  # the one the API made stays
    r = subprocess.run([sys.executable, "-m", "groundstation", "logs", "recover", str(flight), "-o",
                        str(tmp_path / "again.mcap")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    made = Path(r.stdout.strip())
    assert made == tmp_path / "again.mcap" and made.read_bytes() == by_rest.read_bytes()  # the same recovery
    assert hashlib.sha256(flight.read_bytes()).hexdigest() == before  # the original untouched
    check = verify(made)
    assert check.per_topic["/vehicle/telemetry"] > 300 and check.end_ns is not None
    assert {"station", "link", "parameters"} <= set(check.metadata)  # the metadata recovered too
    assert killed_ns - check.end_ns <= 1e9, (killed_ns - check.end_ns) / 1e9  # the open chunk, no more, lost
    listed = subprocess.run([sys.executable, "-m", "groundstation", "logs", "list", "--log-dir", str(logs)],
                            capture_output=True, text=True, timeout=60)
    finished = {f["name"]: f["finished"] for f in json.loads(listed.stdout)}
    assert finished[flight.name] is False and finished[by_rest.name] is True


@pytest.mark.timeout(180)
def test_every_message_of_a_real_flight_decodes_back_to_what_was_published(tmp_path: Path) -> None:
    from groundstation.core.config import SessionConfig
    from groundstation.programs.apps.fly import fly
    from protocols.messages import TOPICS, from_jsonable
    from tests.missions import SHORT

    mission = tmp_path / "short.json"
    mission.write_text(json.dumps(SHORT))
    bus = Bus()
    published: dict[str, list[tuple[int, str]]] = {}
    bus.on_every(lambda topic, msg: published.setdefault(topic, []).append((msg.t_ns, repr(msg))))  # (NaN == NaN)
    out = fly(str(mission), SessionConfig(log_dir=str(tmp_path / "logs")), bus=bus)
    assert out["completed"]
    recorded: dict[str, list[tuple[int, str]]] = {}
    for path in (tmp_path / "logs").glob("*.mcap"):  # the ground's (before and after), the flight's
        verify(path)
        for topic, data, _ in json_messages(path):
            if topic in TOPICS:  # (not the Foxglove views derived from them)
                msg = from_jsonable(TOPICS[topic], data)
                recorded.setdefault(topic, []).append((msg.t_ns, repr(msg)))
    published.pop(RecorderStatus.TOPIC)  # (its own last report may come after it stopped)
    recorded.pop(RecorderStatus.TOPIC)
    assert set(recorded) == set(published) and len(published) >= 12
    for topic, sent in published.items():
        assert sorted(recorded[topic]) == sorted(sent), topic


def test_mission_edits_are_recorded_with_each_version(tmp_path: Path) -> None:
    from tests.missions import MISSION5

    with served(tmp_path) as (url, _):
        api = httpx.Client(base_url=url + "/api/v1", timeout=10)
        mid = api.post("/missions", json=MISSION5).json()["id"]
        assert api.put(f"/missions/{mid}", json={**MISSION5, "name": "changed"}).status_code == 200
        assert api.delete(f"/missions/{mid}").status_code == 204
        api.get("/vehicle")
    (ground,) = (tmp_path / "logs").glob("*-ground.mcap")
    verify(ground)
    edits = [data for topic, data, _ in json_messages(ground) if topic == "/mission/edit"]
    assert [(e["mission_id"], e["action"]) for e in edits] == [(mid, "created"), (mid, "replaced"), (mid, "deleted")]
    assert json.loads(edits[0]["mission_json"])["name"] == "five" and edits[2]["mission_json"] == ""
    assert json.loads(edits[1]["mission_json"])["name"] == "changed"
