"""One radio for several vehicles: the highest thermal rate at which they fit its budget, its
line as the station says it, a fleet too large for any rate refused by how many can share, and
the rate's ceiling the C app's own."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from groundstation.core.radio import RADIO_BUDGET, THERMAL_EVERY_MAX, RadioError, plan, share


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
