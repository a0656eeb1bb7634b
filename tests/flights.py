"""Lockstep flights of the real plant against the real flight core, for the unit tier."""

from __future__ import annotations

from collections.abc import Callable

from firmware_bridge.plant import Plant
from groundstation.core.flight.core import FlightCore
from groundstation.programs.lockstep.harness import lockstep
from groundstation.programs.lockstep.scenario import take_off_at


def hover_flight(plant: Plant, core: FlightCore, duration_s: float, height_m: float = 1.5,
                 each: Callable[[float, Plant, FlightCore], None] | None = None) -> None:
    """Calibrate on the floor, take off to height_m and hold, calling `each` every tick."""

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, height_m)
        if each is not None:
            each(t, p, c)

    lockstep(plant, core, duration_s, hook)
