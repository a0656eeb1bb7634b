"""The rooftop survey end to end: a survey mission flown by `fly` over the built-in block through
the real link, its log mapped by `beavis-gs survey map` into a thermal map, a height map and the
roof table, the roof found against the world's, and the same through the API; and what the
mapping refuses: a log with no thermal frames, products already there, a damaged world file."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest

from tests.missions import SURVEY_F
from tests.stations import RIDE_THROUGH_S, answer_of, served


def _cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "groundstation.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def survey_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The survey of roof F flown through the link (about a minute)."""
    d = tmp_path_factory.mktemp("survey")
    (d / "survey.json").write_text(json.dumps(SURVEY_F))
    r = _cli("fly", str(d / "survey.json"), "--world", "block", "--log-dir", str(d / "logs"),
             "--link-timeout-s", str(RIDE_THROUGH_S), timeout=240.0)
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
    before = {p.name: p.read_bytes() for p in out_dir.iterdir()}
    again = _cli("survey", "map", str(survey_log), "-o", str(out_dir))
    assert again.returncode == 1 and "exists already: nothing was overwritten" in again.stderr
    assert {p.name: p.read_bytes() for p in out_dir.iterdir()} == before


def test_a_log_without_thermal_frames_and_a_damaged_world_are_refused_by_name(survey_log: Path,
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


def test_the_api_maps_a_logs_survey_and_the_roofs_against_the_stations_world(survey_log: Path,
                                                                             tmp_path: Path) -> None:
    (tmp_path / "logs").mkdir()
    shutil.copy(survey_log, tmp_path / "logs" / survey_log.name)
    with served(tmp_path, "--world", "block") as (url, _):
        api = f"{url}/api/v1/logs/{survey_log.name}/survey"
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
    assert "warm_share (%)" in survey and "<script" not in page and "http" not in survey
