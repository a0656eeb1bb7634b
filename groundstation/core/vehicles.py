"""Who the vehicles of one station's fleet are (`serve --vehicles N`), each flown by a station of
its own. A vehicle is known by an id and a colour that stay the same across restarts, because
both follow from its place in the fleet: the k-th is `b<k>` in the k-th colour. The first keeps a
single vehicle's files (the data directory's `run/`, the log directory itself), so a station
started with one vehicle and later with three finds it again; the others live in
`fleet/b<k>/run/` and the log directory's `b<k>/`.

The emulated fleet is set down on a lattice HOME_SPACING_M apart from the first vehicle's place,
in a row along +y; over a world, each lattice place taken in turn that stands clear of its roofs
and inside its walls (the built-in block's row along +y meets roof F at once)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from groundstation.core.config import ServeSettings
from protocols.world import World, covers, load

VEHICLES_MAX = 8  # emulated vehicles on one station (each a flight process and an emulator)
# Tableau's ten colours less the two a pale or a dark scene would hide (grey, olive): tell-apart on a map.
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
HOME_SPACING_M = 2.0  # the emulated fleet set down in a row along y: two balloons and the separation between
HOME_CLEAR_M = 0.6  # a place clear of a roof or a wall by the balloon's radius and as much again
_ROWS = (0, 1, -1, 2, -2, 3, -3)  # lattice columns (x), nearest first
_ALONG = (0, 1, 2, 3, 4, -1, -2, -3, -4)  # lattice places along a column (y), +y first


@dataclass(frozen=True)
class Vehicle:
    """Who one of the fleet is: its id in the API's paths, its colour on every page, and where it
    was set down (the world's frame, m)."""

    id: str
    colour: str
    home_m: tuple[float, float]


def vehicle_of(k: int, home_m: tuple[float, float] | None = None) -> Vehicle:
    """The fleet's k-th vehicle (k from 1); an emulated one set down at its place in the row."""
    return Vehicle(f"b{k}", COLOURS[(k - 1) % len(COLOURS)], home_m or (0.0, (k - 1) * HOME_SPACING_M))


def fleet_settings(settings: ServeSettings, n: int, links: Sequence[str] = (),
                   pilot_lost_by: Mapping[str, str] | None = None) -> list[tuple[Vehicle, ServeSettings]]:
    """Each of n vehicles with the settings its station runs on: the first the ones given, the
    others with their own run and log directories, seed and place on the floor; with `links`,
    the k-th flown on the k-th (real vehicles, one per link); `pilot_lost_by`: the pilot-lost
    actions of the vehicles that do not take the session's."""
    if not 1 <= n <= VEHICLES_MAX:
        raise ValueError(f"a station flies 1..{VEHICLES_MAX} emulated vehicles, not {n}")
    places = homes(settings.session.home_m, n, None if settings.session.world is None else load(settings.session.world))
    own = pilot_lost_by or {}
    out = []
    for k in range(1, n + 1):
        vehicle = vehicle_of(k, places[k - 1])
        session = replace(settings.session, link=links[k - 1] if links else settings.session.link,
                          pilot_lost=own.get(vehicle.id, settings.session.pilot_lost))
        if k > 1:
            session = replace(session, seed=settings.session.seed + k - 1, home_m=vehicle.home_m,
                              run_dir=str(settings.data_dir / "fleet" / vehicle.id / "run"),
                              log_dir=None if settings.log_dir is None else str(settings.log_dir / vehicle.id))
        out.append((vehicle, replace(settings, session=session)))
    return out


def homes(first: tuple[float, float], n: int, world: World | None) -> list[tuple[float, float]]:
    """Where n vehicles are set down, the first at `first`; ValueError when a world leaves too few
    places clear of its roofs and inside its walls."""
    if world is None:
        return [(first[0], first[1] + k * HOME_SPACING_M) for k in range(n)]
    out = [first]
    for i in _ROWS:
        for j in _ALONG:
            place = (first[0] + i * HOME_SPACING_M, first[1] + j * HOME_SPACING_M)
            if len(out) < n and place not in out and _clear(place, world):
                out.append(place)
    if len(out) < n:
        raise ValueError(f"the world leaves {len(out)} places {HOME_SPACING_M:g} m apart clear of its roofs and "
                         f"walls by {HOME_CLEAR_M:g} m, not {n}: fly fewer vehicles or another world")
    return out


def _clear(place: tuple[float, float], world: World) -> bool:
    """`place` inside the walls and clear of every roof by HOME_CLEAR_M."""
    (x0, y0), (x1, y1) = world.walls.min, world.walls.max
    x, y = place
    if not (x0 + HOME_CLEAR_M <= x <= x1 - HOME_CLEAR_M and y0 + HOME_CLEAR_M <= y <= y1 - HOME_CLEAR_M):
        return False
    return all(_apart_m(place, roof.corners()) > HOME_CLEAR_M for roof in world.roofs)


def _apart_m(place: tuple[float, float], corners: list[tuple[float, float]]) -> float:
    """How far `place` stands from a roof's outline (0 under it)."""
    p = np.asarray(corners, dtype=float)
    if covers(corners, np.array(place[0]), np.array(place[1])):
        return 0.0
    a, b = p, np.roll(p, -1, axis=0)
    ab = b - a
    t = np.clip(np.sum((np.asarray(place) - a) * ab, axis=1) / np.maximum(np.sum(ab**2, axis=1), 1e-18), 0.0, 1.0)
    return float(min(math.dist(place, q) for q in a + t[:, None] * ab))
