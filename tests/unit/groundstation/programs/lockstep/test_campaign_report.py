"""The campaign reports' figures from results of their shape: the paper marked on the faults and
lifetime reports (the campaigns themselves are too slow to fly here)."""

from __future__ import annotations

from typing import Any, cast

from groundstation.programs.lockstep.campaign_report import campaign_report
from groundstation.programs.lockstep.campaigns.lifetime import PAPER_LIFETIME_MIN


def test_the_paper_is_marked_on_the_faults_and_lifetime_reports() -> None:
    """The figures of two campaigns too slow to fly here, from results of their shape."""
    detector = {"detect_p50_s": 0.4, "detect_p90_s": 0.6, "fault_flights": 4, "recovered_fraction": 0.75,
                "detect_times_s": [0.3, 0.4, 0.5, 0.6]}
    faults = {"campaign": "faults", "n": 4, "seed": 0, "wind_mps": 1.0, "paper": {"detect_p90_s": 5.5},
              "detectors": {"beavis": detector, "paper": {**detector, "detect_times_s": [1.3, 1.4, 1.5]}},
              "four_motor_reference": {"landed_within_0_5_m_fraction": 1.0}}
    page = campaign_report(faults)
    assert page.count('class="plot"') == 2 and "the paper: 90 % within 5.5 s" in page
    assert "<td>detect_p90_s</td><td class=\"num\">5.5</td><td class=\"num\">0.6</td>" in page  # paper, ours
    caps = {"0": 700.0, "25": 61.0, "50": 35.0, "75": 23.0, "100": 18.0}
    lifetime = {"campaign": "lifetime", "heading": caps, "free_heading": caps, "crazyflie_min": 6.2,
                "paper": {**PAPER_LIFETIME_MIN, "heading_0_min_over": 120, "free_heading_0_min_over": 120}}
    page = campaign_report(cast(dict[str, Any], lifetime))
    assert page.count('class="plot"') == 1 and "Flight time against the motor duty cycle" in page
