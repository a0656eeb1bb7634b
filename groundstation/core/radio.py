"""One Crazyradio shared by several vehicles: what each takes of its 250 kbps at the station's
rates, and the thermal camera's rate each must be lowered to for all of them to fit (a BEAVIS's
thermal frames are half its traffic). cflib's swarm flies several Crazyflies on one radio, each
at its own address; the radio serves them in turn, so they share its air time.

The shares are measured, not derived: the radio's ack payloads, retries and the log blocks' sizes
make a count from first principles wrong by more than the headroom kept."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

HOVER_SHARE = 0.381  # one vehicle flying, its thermal camera at 4 Hz: bench loop --vehicles 3 (0.3806 each)
THERMAL_SHARE = 0.193  # of that, the camera's frames: bench loop --camera (docs/BENCHMARKS.md, issue 17)
RADIO_BUDGET = 0.9  # of the radio the vehicles sharing it may plan to take: the rest for retries
THERMAL_EVERY_MAX = 8  # the app's beavis.thermEvery ceiling: half a frame a second
THERM_EVERY = "beavis.thermEvery"  # the app's parameter: one whole thermal frame sent in this many


class RadioError(ValueError):
    """Vehicles that cannot share one radio at any thermal rate: the message says how many can."""


@dataclass(frozen=True)
class RadioPlan:
    """The vehicles on one radio, the thermal frames each sends (one in `thermal_every`) and the
    share of the radio they are planned to take together."""

    vehicles: tuple[str, ...]
    thermal_every: int
    planned_share: float

    def says(self) -> str:
        full = len(self.vehicles) * HOVER_SHARE
        who = ", ".join(self.vehicles)
        if self.thermal_every == 1:
            return f"{who} share one radio: {100 * full:.0f} % of its 250 kbps at full rates"
        return (f"{who} share one radio: {100 * full:.0f} % of its 250 kbps at full rates; each thermal camera "
                f"lowered to one frame in {self.thermal_every} ({4.0 / self.thermal_every:.2g} Hz): "
                f"{100 * self.planned_share:.0f} %")


def share(thermal_every: int = 1) -> float:
    """One vehicle's share of the radio with its thermal camera sending one frame in `thermal_every`."""
    return HOVER_SHARE - THERMAL_SHARE + THERMAL_SHARE / thermal_every


def plan(vehicles: Sequence[str]) -> RadioPlan:
    """The highest thermal rate at which `vehicles` fit one radio within RADIO_BUDGET; RadioError
    when even the lowest leaves them past it."""
    n = len(vehicles)
    for every in range(1, THERMAL_EVERY_MAX + 1):
        if n * share(every) <= RADIO_BUDGET:
            return RadioPlan(tuple(vehicles), every, round(n * share(every), 3))
    fit = int(RADIO_BUDGET // share(THERMAL_EVERY_MAX))
    raise RadioError(f"{n} vehicles on one radio take {100 * n * share(THERMAL_EVERY_MAX):.0f} % of its 250 kbps "
                     f"even with each thermal camera at one frame in {THERMAL_EVERY_MAX}: at most {fit} share one")
