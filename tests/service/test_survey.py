"""The rooftop survey end to end: a survey mission flown by `fly` over the built-in block through
the real link, its log mapped by `beavis-gs survey map` into a thermal map, a height map and the
roof table, the roof found against the world's, and the same through the API; the live map on a
bus, and a fleet survey's one map from two vehicles' buses; and what the mapping refuses: a log
with no thermal frames, products already there, a damaged world file, a survey flown beside a
roof taller than its separation."""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders

from groundstation.core.bus import Bus
from groundstation.core.mapping.live_survey import LiveSurvey
from groundstation.core.mission.fleet_survey import part_missions
from groundstation.core.mission.model import Mission
from groundstation.programs.lockstep.campaigns import thermal
from protocols.messages import (
    FlightState,
    MissionStatus,
    SessionEvent,
    SurveyGrid,
    SurveyStatus,
    Telemetry,
    ThermalFrame,
)
from protocols.states import EventKind, MissionState, SessionState, Severity
from protocols.world import block
from tests.missions import MISSION5, SURVEY_F
from tests.stations import Pilot, answer_of, served
from tests.waiting import eventually


def _cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "groundstation", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def survey_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The survey of roof F flown through the link (about a minute)."""
    d = tmp_path_factory.mktemp("survey")
    (d / "survey.json").write_text(json.dumps(SURVEY_F))
    r = _cli("fly", str(d / "survey.json"), "--world", "block", "--log-dir", str(d / "logs"),
             timeout=240.0)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["completed"] and out["waypoints_reached"] == out["waypoints"] > 8, out
    assert "frames" in r.stderr  # the pre-flight check counts the survey's planned frames
    return Path(out["log_file"])


def test_a_flown_survey_maps_into_its_roofs_temperatures_and_table(survey_log: Path, tmp_path: Path) -> None:
    out_dir = tmp_path / "map"
    r = _cli("survey", "map", str(survey_log), "-o", str(out_dir), "--world", "block", timeout=120.0)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["files"] == ["thermal_map.png", "height_map.png", "roofs.csv", "survey.json"]
    assert summary["frames"] > 100 and summary["coverage_pct"] >= 95.0
    (roof,) = summary["roofs"]  # roof F, and nothing else in the polygon
    assert roof["height_m"] == pytest.approx(0.2, abs=0.05) and roof["imaged_pct"] > 95.0
    assert roof["median_c"] == pytest.approx(13.0, abs=1.0)  # the world's F: 13 C, the ground 8 C
    (match,) = [m for m in summary["world_roofs"] if m["name"] == "F"]
    assert match["found"] == roof["roof"] and abs(match["area_error_pct"]) < 15.0, match
    with (out_dir / "roofs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["world_roof"] == "F" and float(rows[0]["area [m2]"]) == roof["area_m2"]
    for name in ("thermal_map.png", "height_map.png"):
        png = cv2.imread(str(out_dir / name))
        assert png is not None and png.shape[0] > 100
    thermal = cv2.imread(str(out_dir / "thermal_map.png"))
    assert thermal is not None and len(np.unique(thermal.reshape(-1, 3), axis=0)) > 50  # a map, not a blank
    grids: dict[str, object] = {}
    with survey_log.open("rb") as f:  # the live map, as the station built it in flight, in the log
        reader = make_reader(f, validate_crcs=True, decoder_factories=[ProtobufDecoders()])
        for schema, channel, _m, decoded in reader.iter_decoded_messages(
                topics=["/survey/thermal_map", "/survey/height_map"]):
            grids[channel.topic] = (schema.name if schema else "", decoded)
        for _s, _c, message in reader.iter_messages(topics=["/survey/status"]):
            grids["/survey/status"] = ("", json.loads(message.data))
    assert grids["/survey/thermal_map"][0] == "foxglove.Grid"  # type: ignore[index]
    live = grids["/survey/thermal_map"][1]  # type: ignore[index]
    values = np.frombuffer(live.data, dtype="<f4")
    assert live.row_stride == 4 * live.column_count and len(values) % live.column_count == 0
    assert np.isfinite(values).mean() > 0.3 and 7.0 < float(np.nanmedian(values)) < 14.0
    status = grids["/survey/status"][1]  # type: ignore[index]
    assert status["frames"] > 100 and status["coverage_pct"] >= 90.0 and len(status["roof_area_m2"]) == 1
    before = {p.name: p.read_bytes() for p in out_dir.iterdir()}
    again = _cli("survey", "map", str(survey_log), "-o", str(out_dir))
    assert again.returncode == 1 and "exists already: nothing was overwritten" in again.stderr
    assert {p.name: p.read_bytes() for p in out_dir.iterdir()} == before


def test_a_log_without_thermal_frames_a_damaged_world_and_a_roof_too_tall_are_refused_by_name(survey_log: Path,
                                                                              tmp_path: Path) -> None:
    topics = "/flight/state,/vehicle/telemetry,/session/event,/mission/status"
    cut = _cli("logs", "export", survey_log.name, "--log-dir", str(survey_log.parent), "--topics", topics,
               "-o", str(tmp_path / "no-thermal.mcap"))
    assert cut.returncode == 0, cut.stderr
    r = _cli("survey", "map", str(tmp_path / "no-thermal.mcap"), "-o", str(tmp_path / "out"))
    assert r.returncode == 1 and "no thermal frames to map" in r.stderr and r.stdout == ""
    assert not (tmp_path / "out").exists()
    world = tmp_path / "world.json"
    world.write_text('{"roofs": [{"box": [0, 0, 1, 1], "height_m": 0.5}]}')
    bad = _cli("survey", "map", str(survey_log), "--world", str(world))
    assert bad.returncode != 0 and "roofs.0.temp_c: Field required" in bad.stderr
    assert world.read_text().startswith('{"roofs"')  # (nothing done to it)
    beside_e = {**SURVEY_F, "surveys": [{**SURVEY_F["surveys"][0],
                                         "polygon": [[-2.1, 0.4], [0.8, 0.4], [0.8, 2.8], [-2.1, 2.8]]}]}
    (tmp_path / "beside-e.json").write_text(json.dumps(beside_e))
    refused = _cli("fly", str(tmp_path / "beside-e.json"), "--world", "block", timeout=120.0)
    assert refused.returncode != 0 and "surveys.0: roof E (1.2 m) stands within 0.2 m" in refused.stderr
    assert "survey at 1.40 m or more" in refused.stderr
    # The block's survey needs 121 mAh with its climbs onto the roofs (118 flown), 72 without them:
    # at 50 % the battery holds 90 mAh above its reserve, so it is refused before it arms.
    whole = tmp_path / "block-survey.json"
    whole.write_text(thermal.survey_mission(block()).model_dump_json())
    short = _cli("fly", str(whole), "--world", "block", "--sim-battery-pct", "50", timeout=120.0)
    assert short.returncode != 0 and "not enough energy: needs about 3.4 min and 121 mAh" in short.stderr
    held = re.search(r"holds about [\d.]+ min \((\d+) mAh above the 20% low-battery return\)", short.stderr)
    assert held is not None and 72 < int(held.group(1)) < 121 and short.stdout == ""


def test_the_api_maps_a_logs_survey_and_the_roofs_against_the_stations_world(survey_log: Path,
                                                                             tmp_path: Path) -> None:
    (tmp_path / "logs").mkdir()
    shutil.copy(survey_log, tmp_path / "logs" / survey_log.name)
    world = tmp_path / "block.json"
    world.write_text(json.dumps(block().model_dump(mode="json")))
    with served(tmp_path, "--world", str(world)) as (url, _):
        api = f"{url}/api/v1/logs/{survey_log.name}/survey"
        eventually(lambda: Pilot(url, "alice").status()["link"]["connected"], 30, "the vehicle up, its world read")
        world.write_text('{"roofs": [')  # (edited after the start, and broken: the station keeps what it read)
        r = answer_of(httpx.get(api, timeout=60.0))  # (mapping takes seconds: 202 and a job)
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["coverage_pct"] >= 95.0 and len(body["roofs"]) == 1
        assert [m["name"] for m in body["world_roofs"]] == ["F"]  # the station's --world, roof F in the polygon
        png = httpx.get(url + body["urls"]["thermal_png"], timeout=60.0)
        assert png.status_code == 200 and png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
        table = httpx.get(url + body["urls"]["csv"], timeout=60.0)
        assert table.headers["content-type"].startswith("text/csv") and "area [m2]" in table.text
        roofs = answer_of(httpx.get(api, params={"warm_threshold_c": 12.0}, timeout=60.0)).json()["roofs"]
        assert roofs[0]["warm_threshold_c"] == 12.0 and roofs[0]["warm_share_pct"] > 50.0
        missing = httpx.get(f"{url}/api/v1/logs/nope-flight.mcap/survey")
        assert missing.status_code == 404
        bad = httpx.get(api, params={"format": "gif"})
        assert bad.status_code == 422


def test_the_flight_report_has_the_surveys_map_coverage_and_roofs(survey_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "report.html"
    r = _cli("logs", "report", str(survey_log), "-o", str(out), timeout=120.0)
    assert r.returncode == 0, r.stderr
    page = out.read_text()
    survey = page[page.index("<h2>Survey</h2>"):]
    assert 'src="data:image/png;base64,' in survey and "% of the" in survey and "1 roof(s) found" in survey
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", survey)  # (base64 may spell "http" by chance)
    assert "warm_share (%)" in survey and "<script" not in page and "http" not in text


def _status(mission_id: str) -> MissionStatus:
    return MissionStatus(t_ns=time.monotonic_ns(), mission_id=mission_id, leg=1, of_legs=9, state=MissionState.FLYING,
                         distance_m=None, eta_s=None, energy_ok=True, reached=())


def _fly_over(bus: Bus, seconds: float, t0: int) -> None:
    """From t0 (ns), a pose at 0.75 m over the floor every 0.1 s along y = 1.6, a 10 C frame every 0.2 s."""
    for k in range(int(seconds * 10)):
        t = t0 + k * 100_000_000
        bus.publish(Telemetry(t_ns=t, t_vehicle_ms=0, gyro_z_dps=0.0, acc_x_g=0.0, acc_y_g=0.0, acc_z_g=1.0,
                              zrange_mm=750, flow_dx=0, flow_dy=0, flow_squal=100, vbat_v=4.0, last_seq=0))
        bus.publish(FlightState(t_ns=t, x=-2.0 + 0.1 * k, y=1.6, z=0.75, vx=0.3, vy=0.0, vz=0.0, yaw=0.0, sep=0.75,
                                mode=2))
        if k % 2 == 0:
            bus.publish(ThermalFrame(t_ns=t, frame_id=k, width=32, height=24, celsius=(10.0,) * 768, min_c=10.0,
                                     max_c=10.0, dropped=0, first_chunk_t_ns=t))
        time.sleep(0.01)


def test_a_survey_missions_map_grows_on_the_bus_and_another_mission_maps_nothing() -> None:
    bus = Bus()
    missions = {"s": Mission.model_validate(SURVEY_F), "w": Mission.model_validate(MISSION5)}
    grids, status = bus.subscribe(SurveyGrid, depth=100), bus.subscribe(SurveyStatus, depth=100)
    live = LiveSurvey(bus, missions.get)
    try:
        t0 = time.monotonic_ns()
        bus.publish(_status("w"))
        _fly_over(bus, 1.5, t0)
        time.sleep(0.3)
        assert live.mapper is None and grids.drain() == []
        bus.publish(_status("s"))
        _fly_over(bus, 2.5, t0 + 2_000_000_000)
        eventually(lambda: live.mapper is not None and live.mapper.frames_placed >= 10, 5, "the frames mapped")
        live.publish()
        layers = {g.layer: g for g in grids.drain()}
        assert set(layers) == {"thermal", "height"}
        thermal = layers["thermal"]
        values = np.array(thermal.values).reshape(thermal.height, thermal.width)
        assert np.nanmedian(values) == 10.0 and 0.05 < np.isfinite(values).mean() < 1.0
        last = status.drain()[-1]
        assert last.mission_id == "s" and last.frames >= 10 and 0.0 < last.coverage_pct < 100.0
        assert last.roof_area_m2 == () and not math.isnan(last.surveyed_m2)  # flown over the bare floor
    finally:
        live.close()


def test_a_frame_the_map_cannot_read_stops_that_map_says_why_and_the_next_survey_maps() -> None:
    """The live map's thread never dies of what it is given: a frame whose size is not its pixels
    ends this mission's map with a survey event and the status's error naming it, and the same
    thread maps the survey flown next."""
    bus = Bus()
    missions = {"s": Mission.model_validate(SURVEY_F)}
    events, status = bus.subscribe(SessionEvent, depth=100), bus.subscribe(SurveyStatus, depth=100)
    live = LiveSurvey(bus, missions.get)
    try:
        t0 = time.monotonic_ns()
        bus.publish(_status("s"))
        _fly_over(bus, 0.5, t0)
        eventually(lambda: live.mapper is not None and live.mapper.frames_placed >= 2, 5, "the first frames mapped")
        bus.publish(ThermalFrame(t_ns=t0 + 600_000_000, frame_id=99, width=32, height=24, celsius=(10.0,) * 700,
                                 min_c=10.0, max_c=10.0, dropped=0, first_chunk_t_ns=t0 + 600_000_000))
        eventually(lambda: live.mapper is None, 5, "the map stopped")
        said = [e for e in events.drain() if e.kind == EventKind.SURVEY]
        assert len(said) == 1 and said[0].severity == Severity.WARNING
        assert said[0].reason.startswith("the survey map stopped placing a frame: ValueError: cannot reshape")
        last = status.drain()[-1]
        assert last.error == said[0].reason and last.mission_id == "s" and last.frames >= 2
        bus.publish(_status("s"))  # (the same flight going on: its map stays stopped)
        time.sleep(0.2)
        assert live.mapper is None and not [e for e in events.drain() if e.kind == EventKind.SURVEY]
        bus.publish(replace(_status("s"), state=MissionState.CLIMBING))  # (flown again)
        _fly_over(bus, 0.5, t0 + 2_000_000_000)
        eventually(lambda: live.mapper is not None and live.mapper.frames_placed >= 2, 5, "the next survey mapped")
        assert live._thread.is_alive()
    finally:
        live.close()


def _fly_along(bus: Bus, y: float, seconds: float, t0: int, celsius: float) -> None:
    """`_fly_over`, along y = `y` with frames of `celsius`."""
    for k in range(int(seconds * 10)):
        t = t0 + k * 100_000_000
        bus.publish(Telemetry(t_ns=t, t_vehicle_ms=0, gyro_z_dps=0.0, acc_x_g=0.0, acc_y_g=0.0, acc_z_g=1.0,
                              zrange_mm=750, flow_dx=0, flow_dy=0, flow_squal=100, vbat_v=4.0, last_seq=0))
        bus.publish(FlightState(t_ns=t, x=-1.5 + 0.1 * k, y=y, z=0.75, vx=0.3, vy=0.0, vz=0.0, yaw=0.0, sep=0.75,
                                mode=2))
        if k % 2 == 0:
            bus.publish(ThermalFrame(t_ns=t, frame_id=k, width=32, height=24, celsius=(celsius,) * 768,
                                     min_c=celsius, max_c=celsius, dropped=0, first_chunk_t_ns=t))
        time.sleep(0.005)


def test_a_fleet_surveys_parts_build_one_map_each_frame_placed_from_its_own_vehicle() -> None:
    """Two vehicles' buses, each flying its part of one fleet survey at the same moments: one map of
    the whole, the cooler vehicle's frames where it flew and the warmer's where it flew (never the
    other's pose), on both buses; a mission that is no fleet survey's part maps nothing here."""
    whole = Mission.model_validate(SURVEY_F)
    parts = part_missions(whole, "whole", [("b1", (0.0, 0.0)), ("b2", (0.0, 4.0))])
    missions = {"whole": whole, "b1-part": parts[0], "b2-part": parts[1], "s": whole}
    a, b = Bus(), Bus()
    grids = {"b1": a.subscribe(SurveyGrid, depth=100), "b2": b.subscribe(SurveyGrid, depth=100)}
    live = LiveSurvey({"b1": a, "b2": b}, missions.get)
    try:
        a.publish(_status("s"))  # (a vehicle's own survey: its own LiveSurvey's, not the fleet's)
        time.sleep(0.2)
        assert live.mapper is None
        t0 = time.monotonic_ns()
        a.publish(_status("b1-part"))
        b.publish(_status("b2-part"))
        flying = [threading.Thread(target=_fly_along, args=(bus, y, 2.0, t0, c))
                  for bus, y, c in ((a, 0.8, 10.0), (b, 2.4, 20.0))]
        for each in flying:
            each.start()
        for each in flying:
            each.join()
        eventually(lambda: live.mapper is not None and live.mapper.frames_placed == 20, 10, "both vehicles' frames")
        live.publish()
        for vehicle in ("b1", "b2"):
            thermal = [g for g in grids[vehicle].drain() if g.layer == "thermal"][-1]  # (the one just published)
            assert thermal.mission_id == "whole"
            values = np.array(thermal.values).reshape(thermal.height, thermal.width)
            ys = thermal.y0 + thermal.cell_m * (np.arange(thermal.height) + 0.5)
            cool, warm = (values[int(np.argmin(np.abs(ys - y)))] for y in (0.8, 2.4))
            assert np.nanmedian(cool) == 10.0 and np.nanmedian(warm) == 20.0, vehicle
    finally:
        live.close()


def _event(to: SessionState) -> SessionEvent:
    return SessionEvent(t_ns=time.monotonic_ns(), from_state=SessionState.MISSION, to_state=to, reason="test",
                        by="auto", kind=EventKind.TRANSITION)


def test_a_fleet_surveys_part_whose_vehicle_is_lost_or_goes_home_early_is_said_unflown() -> None:
    """The merged map's status names the vehicles that left their parts before the end (lost, or
    home), never one that finished its part, and forgets a loss the vehicle came back from."""
    whole = Mission.model_validate(SURVEY_F)
    parts = part_missions(whole, "whole", [("b1", (0.0, 0.0)), ("b2", (0.0, 4.0)), ("b3", (2.0, 0.0))])
    missions = {"whole": whole, **{f"b{k}-part": part for k, part in enumerate(parts, 1)}}
    buses = {"b1": Bus(), "b2": Bus(), "b3": Bus()}
    status = buses["b1"].subscribe(SurveyStatus, depth=100)
    live = LiveSurvey(buses, missions.get)
    try:
        for v, bus in buses.items():
            bus.publish(_status(f"{v}-part"))
        eventually(lambda: len(live._parts) == 3, 5, "every part started")
        buses["b1"].publish(replace(_status("b1-part"), state=MissionState.DONE))
        for v, to in (("b1", SessionState.RETURNING), ("b2", SessionState.DISCONNECTED),
                      ("b3", SessionState.DISCONNECTED)):
            buses[v].publish(_event(to))
        buses["b3"].publish(_event(SessionState.MISSION))  # (b3's link back: its part flown on)
        eventually(lambda: live.unflown() == ("b2",), 5, "b2's part left")
        live.publish()
        assert status.drain()[-1].unflown == ("b2",)
    finally:
        live.close()
