"""A parameter file flown (`--params FILE`): the campaign's workers and the live station's flight
process fly its values, and a file that cannot be flown is refused before anything starts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from groundstation.core.flight.params import FlightParams
from groundstation.programs.apps.params_file import write_params
from tests.stations import Pilot, follow, served


def _tuned(tmp_path: Path, **values: float) -> Path:
    path = tmp_path / "tuned.json"
    write_params(FlightParams().with_values(values), path, {"by": "the test"})
    return path


def _faults(*args: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "groundstation", "campaign", "faults", "--n", "12", "--seed", "2",
                          "--wind", "2", "--quiet", *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout)["detectors"]["beavis"]


def test_a_campaign_flies_the_files_values_in_its_workers(tmp_path: Path) -> None:
    """A hair-trigger threshold raises false alarms that the built-in one never does: the value
    reached the pool's workers, not only the command line."""
    assert _faults()["false_alarms"] == 0
    assert _faults("--params", str(_tuned(tmp_path, **{"fault_monitor.threshold": 5.0})))["false_alarms"] > 0


def test_the_live_station_flies_the_files_threshold(tmp_path: Path) -> None:
    with served(tmp_path, "--params", str(_tuned(tmp_path, **{"fault_monitor.threshold": 75.0}))) as (url, _):
        with Pilot(url, "alice").stream("/flight/fault_residuals") as ws:
            (msg,) = follow(ws, lambda m: m["topic"] == "/flight/fault_residuals", 30)[-1:]
    d = msg["data"]
    ours = {t for det, t in zip(d["detectors"], d["thresholds"], strict=True) if det == "beavis"}
    assert ours == {75.0}


def test_a_file_that_cannot_be_flown_stops_serve_fly_and_campaign_before_they_start(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    obj = FlightParams().to_json()
    obj["fault_monitor"]["threshold"] = 6000.0
    bad.write_text(json.dumps(obj))
    for command in (("campaign", "faults"), ("serve", "--port", "0"), ("fly", "mission.json")):
        out = subprocess.run([sys.executable, "-m", "groundstation", *command, "--params", str(bad)],
                             capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert out.returncode == 2 and out.stdout == "", command
        assert "fault_monitor.threshold = 6000 is outside its range 5..500" in out.stderr, command
