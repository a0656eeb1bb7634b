"""Who the vehicles of one station's fleet are (`serve --vehicles N`), each flown by a station of
its own. A vehicle is known by an id and a colour that stay the same across restarts, because
both follow from its place in the fleet: the k-th is `b<k>` in the k-th colour. The first keeps a
single vehicle's files (the data directory's `run/`, the log directory itself), so a station
started with one vehicle and later with three finds it again; the others live in
`fleet/b<k>/run/` and the log directory's `b<k>/`."""

from __future__ import annotations

from dataclasses import dataclass, replace

from groundstation.core.config import ServeSettings

VEHICLES_MAX = 8  # emulated vehicles on one station (each a flight process and an emulator)
# Tableau's ten colours less the two a pale or a dark scene would hide (grey, olive): tell-apart on a map.
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
HOME_SPACING_M = 2.0  # the emulated fleet set down in a row along y: two balloons and the separation between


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


def fleet_settings(settings: ServeSettings, n: int) -> list[tuple[Vehicle, ServeSettings]]:
    """Each of n vehicles with the settings its station runs on: the first the ones given, the
    others with their own run and log directories, seed and place on the floor."""
    if not 1 <= n <= VEHICLES_MAX:
        raise ValueError(f"a station flies 1..{VEHICLES_MAX} emulated vehicles, not {n}")
    first = settings.session.home_m
    out = [(vehicle_of(1, first), settings)]
    for k in range(2, n + 1):
        vehicle = vehicle_of(k, (first[0], first[1] + (k - 1) * HOME_SPACING_M))
        session = replace(settings.session, seed=settings.session.seed + k - 1, home_m=vehicle.home_m,
                          run_dir=str(settings.data_dir / "fleet" / vehicle.id / "run"),
                          log_dir=None if settings.log_dir is None else str(settings.log_dir / vehicle.id))
        out.append((vehicle, replace(settings, session=session)))
    return out
