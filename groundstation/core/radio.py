"""One Crazyradio shared by several vehicles: what each takes of its 250 kbps at the station's
rates, and the thermal camera's rate each must be lowered to for all of them to fit (a BEAVIS's
thermal frames are half its traffic). cflib's swarm flies several Crazyflies on one radio, each
at its own address; the radio serves them in turn, so they share its air time.

The shares are measured, not derived: the radio's ack payloads, retries and the log blocks' sizes
make a count from first principles wrong by more than the headroom kept.

Real vehicles are given as cflib radio URIs (`radio://DONGLE/CHANNEL/RATE/ADDRESS`): those naming
one dongle share it, and must name its one channel and data rate (the radio would retune between
every packet, and the budget here is one channel's); two on one channel with one address are one
Crazyflie answering twice, and are refused wherever they are."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

HOVER_SHARE = 0.381  # one vehicle flying, its thermal camera at 4 Hz: bench loop --vehicles 3 (0.3806 each)
THERMAL_SHARE = 0.193  # of that, the camera's frames: bench loop --camera (docs/BENCHMARKS.md, issue 17)
RADIO_BUDGET = 0.9  # of the radio the vehicles sharing it may plan to take: the rest for retries
THERMAL_EVERY_MAX = 8  # the app's beavis.thermEvery ceiling: half a frame a second
THERM_EVERY = "beavis.thermEvery"  # the app's parameter: one whole thermal frame sent in this many


# cflib's radio URI and its defaults (radiodriver.py): channel 2, 2 Mbps, address E7E7E7E7E7; "*" the first dongle
_RADIO_URI = re.compile(r"radio://(\*|\d+)(?:/(\d+)(?:/(250K|1M|2M)(?:/([0-9A-Fa-f]{10}))?)?)?/?(?:\?.*)?")


class RadioError(ValueError):
    """Vehicles that cannot share one radio at any thermal rate, or links that cannot be flown
    together: the message names them and says what would fit."""


@dataclass(frozen=True)
class RadioLink:
    """Where a radio URI reaches its Crazyflie: the dongle, and the channel, data rate and address."""

    dongle: str
    channel: int
    rate: str
    address: str


def radio_link(uri: str) -> RadioLink | None:
    """The radio a cflib URI names, with cflib's defaults filled in; None for any other link."""
    m = _RADIO_URI.fullmatch(uri)
    if m is None:
        return None
    dongle, channel, rate, address = m.groups()
    address = (address or "E7E7E7E7E7").upper()
    return RadioLink("0" if dongle == "*" else dongle, int(channel or 2), rate or "2M", address)


def shared(links: Mapping[str, str]) -> list[tuple[str, ...]]:
    """The vehicles (id: link URI) on each radio two or more of them share; RadioError naming the
    two vehicles given one address on one channel (or one link), or one dongle on two channels."""
    seen: dict[object, str] = {}
    dongles: dict[str, dict[str, RadioLink]] = {}
    for vehicle, uri in links.items():
        link = radio_link(uri)
        where: object = uri if link is None else (link.channel, link.rate, link.address)
        if where in seen:
            raise RadioError(f"{seen[where]} and {vehicle} are given the same vehicle ({uri}): one address on one "
                             "channel is one Crazyflie; give each its own address")
        seen[where] = vehicle
        if link is not None:
            dongles.setdefault(link.dongle, {})[vehicle] = link
    for dongle, on in dongles.items():
        tuned = sorted({f"{link.channel}/{link.rate}" for link in on.values()})
        if len(tuned) > 1:
            raise RadioError(f"{', '.join(on)} share Crazyradio {dongle} on different channels or data rates "
                             f"({', '.join(tuned)}): vehicles on one radio fly on its one channel and rate, each "
                             "at its own address")
    return [tuple(on) for on in dongles.values() if len(on) > 1]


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
