"""Campaigns and the CLI: their JSON keys are an interface; small runs must reproduce the
calibration targets and every result must put the paper's figure beside ours."""


from __future__ import annotations

import pytest

from groundstation.programs.bench.sim import bench_sim
from groundstation.programs.lockstep.campaigns import altitude_step, balloon, speed


def within(value: float, target: float, tolerance: float) -> bool:
    return abs(value / target - 1.0) <= tolerance


def test_speed_reproduces_the_headline_speed_and_yaw_rate() -> None:
    r = speed.run(n=4)
    for key in ("vx_max_mps", "vy_max_mps", "diag_max_mps", "yaw_rate_max_dps", "paper", "geometry"):
        assert key in r
    assert within(r["plane_max_mps"], 2.45, 0.10)
    assert within(r["yaw_rate_max_dps"], 346.0, 0.10)
    assert r["paper"]["vx_max_mps"] == 1.5 and r["paper"]["diag_max_mps"] == 2.45
    assert r["spin_recovery_s"] is not None and r["spin_recovery_s"] < r["paper"]["spin_recovery_s"]


def test_altitude_step_beats_the_papers_response() -> None:
    r = altitude_step.run(n=24, seed=1)
    assert r["n"] == 24 and r["not_back_in_10_s"] == 0
    assert r["response_p50_s"] <= r["response_p90_s"] <= r["paper"]["response_p90_s"]


def test_balloon_sizes_the_papers_vehicle() -> None:
    r = balloon.run(diameter_cm=61.1)
    assert 58.0 < r["takeoff_126g_diameter_cm"] < 64.0
    assert r["payloads"][0]["payload_g"] == 0 and r["payloads"][-1]["payload_g"] == 200
    assert abs(r["ballast_g"] - 57.4) < 5.0  # Table 1's ballast
    with pytest.raises(ValueError, match="diameter-cm"):
        balloon.run(diameter_cm=-3)


def test_bench_sim_reports_its_keys_and_where_a_step_goes() -> None:
    """The keys of `bench sim --json` (an interface); a tiny run, so no figure is judged, but the
    parts timed must add up to no more than the whole step."""
    out = bench_sim(min_s=0.05, sizes=(1, 10), loop_vehicles=2, compile_time=False)  # (no subprocess here)
    assert set(out["steps_per_s"]) == {"1", "10"} and min(out["steps_per_s"].values()) > 0
    assert out["loop_steps_per_s"] > 0 and out["ratio_1000_vs_loop"] > 0
    for parts in out["ms_per_step_by_part"].values():
        assert set(parts) == {"plant", "estimator", "fault_monitor", "controller", "total"}
        assert min(parts.values()) > 0
        assert sum(v for k, v in parts.items() if k != "total") <= parts["total"] + 0.005  # each rounded to 1 us
    assert out["core_tick_us"] > 0


def test_a_surveys_estimate_counts_its_climbs_onto_the_roofs_and_meets_the_flown_energy() -> None:
    """The built-in block's survey flown in lockstep over the block: the pre-flight estimate that
    knows the roofs is within 10 % of the energy flown; without them it is short by more than a third."""
    from firmware_bridge.world import terrain
    from groundstation.core.mission.energy import estimate_mission
    from groundstation.programs.lockstep.campaigns.thermal import survey_mission
    from groundstation.programs.lockstep.harness import fly_mission
    from protocols.world import block, outlines

    world = block()
    mission = survey_mission(world)
    flown = fly_mission(mission, seed=3, terrain=terrain(world), timeout_s=1800.0)
    assert flown.landed
    known = estimate_mission(mission, 100.0, roofs=outlines(world))
    assert abs(known.energy_mAh / flown.energy_mAh - 1.0) <= 0.10
    assert abs(known.flight_time_s / flown.flight_time_s - 1.0) <= 0.10
    assert estimate_mission(mission, 100.0).energy_mAh < 0.65 * flown.energy_mAh
