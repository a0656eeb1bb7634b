"""One radio for several vehicles: the highest thermal rate at which they fit its budget, its
line as the station says it, a fleet too large for any rate refused by how many can share, and
the rate's ceiling the C app's own; the real radios several links share, and one Crazyflie
given twice refused."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from groundstation.core.radio import (
    RADIO_BUDGET,
    THERMAL_EVERY_MAX,
    RadioError,
    RadioLink,
    plan,
    radio_link,
    share,
    shared,
)


@pytest.mark.parametrize(("n", "every"), [(1, 1), (2, 1), (3, 2), (4, 6)])
def test_the_fleet_fits_at_the_highest_thermal_rate_its_budget_allows(n: int, every: int) -> None:
    p = plan([f"b{k}" for k in range(1, n + 1)])
    assert p.thermal_every == every and p.planned_share <= RADIO_BUDGET
    assert every == 1 or n * share(every - 1) > RADIO_BUDGET  # (one step faster would pass it)


def test_the_plan_says_what_it_lowered_and_a_fleet_past_any_rate_is_refused() -> None:
    assert plan(["b1", "b2", "b3"]).says() == ("b1, b2, b3 share one radio: 114 % of its 250 kbps at full rates; "
                                             "each thermal camera lowered to one frame in 2 (2 Hz): 85 %")
    assert plan(["b1", "b2"]).says() == "b1, b2 share one radio: 76 % of its 250 kbps at full rates"
    with pytest.raises(RadioError, match="5 vehicles on one radio take 106 % .* at most 4 share one"):
        plan(["b1", "b2", "b3", "b4", "b5"])


def test_the_thermal_rates_ceiling_is_the_apps() -> None:
    header = (Path(__file__).parents[4] / "firmware_bridge" / "app" / "src" / "beavis_core.h").read_text()
    found = re.search(r"#define BEAVIS_THERMAL_EVERY_MAX (\d+)u", header)
    assert found is not None and int(found.group(1)) == THERMAL_EVERY_MAX


def test_a_radio_uri_is_read_with_cflibs_defaults_and_any_other_link_is_none() -> None:
    assert radio_link("radio://0/80/250K/e7e7e7e7e1") == RadioLink("0", 80, "250K", "E7E7E7E7E1")
    assert radio_link("radio://*/80") == RadioLink("0", 80, "2M", "E7E7E7E7E7")
    assert radio_link("radio://1") == RadioLink("1", 2, "2M", "E7E7E7E7E7")
    assert radio_link("radio://0/80/2M/E7E7E7E7E7?safelink=0") == RadioLink("0", 80, "2M", "E7E7E7E7E7")
    assert radio_link("udp://127.0.0.1:19850") is None and radio_link("radio://0/80/3M") is None


def test_vehicles_on_one_dongle_share_it_and_one_crazyflie_given_twice_is_refused() -> None:
    links = {"b1": "radio://0/80/2M/E7E7E7E7E1", "b2": "radio://1/90/2M/E7E7E7E7E1",
             "b3": "radio://0/80/2M/E7E7E7E7E3", "b4": "udp://127.0.0.1:19850"}
    assert shared(links) == [("b1", "b3")]  # (b2 alone on radio 1: its own radio's whole budget)
    with pytest.raises(RadioError, match=r"b1 and b2 are given the same vehicle \(radio://\*/80/2M/e7e7e7e7e1\)"):
        shared({"b1": "radio://0/80/2M/E7E7E7E7E1", "b2": "radio://*/80/2M/e7e7e7e7e1"})
    with pytest.raises(RadioError, match="b1 and b2 are given the same vehicle"):  # (two dongles, one channel)
        shared({"b1": "radio://0/80/2M/E7E7E7E7E1", "b2": "radio://1/80/2M/E7E7E7E7E1"})
    with pytest.raises(RadioError, match="b1 and b2 are given the same vehicle"):
        shared({"b1": "udp://127.0.0.1:19850", "b2": "udp://127.0.0.1:19850"})
    with pytest.raises(RadioError, match=r"b1, b2 share Crazyradio 0 on different channels .*\(80/2M, 90/2M\)"):
        shared({"b1": "radio://0/80/2M/E7E7E7E7E1", "b2": "radio://0/90/2M/E7E7E7E7E2"})
