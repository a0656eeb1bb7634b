"""Campaigns and the CLI: their JSON keys are an interface; small runs must reproduce the
calibration targets and every result must put the paper's figure beside ours."""


from __future__ import annotations

import json
import subprocess
import sys

import pytest

from groundstation.programs.lockstep.campaigns import faults, lifetime, recovery_bound
from tests.unit.groundstation.programs.lockstep.test_campaigns import within


def test_faults_reports_both_detectors_with_every_key() -> None:
    r = faults.run(n=12, seed=2, wind_mps=1.0)
    keys = {"detect_p50_s", "detect_p90_s", "isolation_accuracy", "missed", "false_alarms",
            "fault_flights", "no_fault_flights", "recovered_fraction"}
    for name in ("paper", "beavis"):
        d = r["detectors"][name]
        assert keys <= d.keys()
        assert d["fault_flights"] == 12 and d["no_fault_flights"] == 12
    ours = r["detectors"]["beavis"]
    assert ours["missed"] == 0 and ours["false_alarms"] == 0
    assert ours["isolation_accuracy"] == 1.0 and ours["detect_p90_s"] <= 1.5
    assert "observability" in r and r["paper"]["detect_p90_s"] == 5.5
    assert r["detectors"]["paper"] == faults.fault_batch(12, 2, 1.0, "paper")  # flown in the second process
    ref = r["four_motor_reference"]
    assert 0.0 <= ref["landed_within_0_5_m_fraction"] <= 1.0
    assert ref["landing_distance_p50_m"] <= ref["landing_distance_p90_m"]


def test_recovery_bound_flies_the_faults_campaigns_flights_and_free_turns_help() -> None:
    """The spinning copy is the `faults` campaign's own fault flights (same figure), the blimp
    copy is them flown heading-held, and instant free turns land at least as many blimps."""
    r = recovery_bound.run(n=16, seed=2, wind_mps=2.0)
    assert r["recovered_fraction"] == faults.fault_batch(16, 2, 2.0, "beavis")["recovered_fraction"]
    assert (
        r["blimp_recovered_fraction"]
        == faults.fault_batch(16, 2, 2.0, "beavis", spin=False)["recovered_fraction"]
    )
    assert r["blimp_recovered_fraction"] <= r["free_turn_recovered_fraction"] <= 1.0
    assert r["free_turn_recovered_fraction"] > 0.5


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "groundstation", *args], capture_output=True, text=True, timeout=120
    )


def test_cli_prints_one_json_object_on_stdout_and_progress_on_stderr() -> None:
    out = _cli("campaign", "balloon", "--json", "--diameter-cm", "90")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["campaign"] == "balloon" and data["diameter_cm"] == 90.0


@pytest.mark.parametrize(
    "args, message",
    [
        (("campaign", "nope"), "invalid choice"),
        (("campaign", "faults", "--n", "0"), "at least 1"),
        (("campaign", "faults", "--wind", "fast"), "wind speed"),
        (("campaign", "speed", "--diameter-cm", "60"), "balloon campaign only"),
        (("campaign", "speed", "--world", "block"), "thermal campaign only"),
        (("campaign", "speed", "--vehicles", "3"), "--vehicles applies to the thermal campaign only"),
        (("campaign", "thermal", "--vehicles", "9"), "--vehicles takes 1..8, not 9"),
        (("fly", "mission.json", "--link-timeout-s", "0"), "link timeout in seconds must be between"),
        (("fly", "mission.json", "--world", "nowhere.json"), "nowhere.json: cannot read it"),
        (("serve", "--world", "random:seven"), "random:SEED takes a whole number"),
        (("survey", "map", "nowhere.mcap"), "nowhere.mcap: cannot read it"),
    ],
)
def test_cli_rejects_bad_input_with_a_message_that_names_it(args: tuple[str, ...], message: str) -> None:
    out = _cli(*args)
    assert out.returncode != 0
    assert message in out.stderr
    assert out.stdout == ""


# (40 s of lockstep flight: here rather than in the unit tier, which `make fast` runs in a minute)
def test_lifetime_matches_the_papers_flight_times_within_ten_percent() -> None:
    """The calibration the issue asks for: 100 % and duty-cycled (25 %) flight times with heading
    held and free, and the Crazyflie, each within 10 % of the paper; hovering over two hours."""
    r = lifetime.run()
    h, f, paper = r["heading"], r["free_heading"], r["paper"]
    assert set(h) == set(f) == {"0", "25", "50", "75", "100"}
    for cap in ("100", "25"):
        assert within(h[cap], paper["heading"][cap], 0.10), (cap, h[cap])
        assert within(f[cap], paper["free_heading"][cap], 0.10), (cap, f[cap])
    assert within(r["crazyflie_min"], paper["crazyflie_min"], 0.10)
    assert h["0"] > 120 and f["0"] > 120
    assert h["100"] < h["50"] < h["25"] < h["0"] and f["100"] > h["100"]


def test_three_vehicles_survey_the_block_in_about_half_the_time_with_the_same_map() -> None:
    """`campaign thermal --world block --vehicles 3`: the fleet's parts into one map, beside one
    vehicle's survey of the same block (about 15 s of lockstep flight)."""
    out = _cli("campaign", "thermal", "--world", "block", "--vehicles", "3", "--quiet")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    fleet = r["fleet"]
    assert fleet["vehicles"] == 3 and fleet["speedup"] > 1.8, fleet["speedup"]
    assert fleet["survey_s"] < r["trials"][0]["flight_s"]
    assert fleet["coverage_pct"] >= 99.0 and fleet["roofs_found_pct"] == 100.0
    assert fleet["map_rmse_c"] <= r["map_rmse_c"] + 0.3  # (the same map, give or take the flights' noise)
    assert fleet["roof_area_error_pct"] <= r["roof_area_error_pct"] + 5.0
