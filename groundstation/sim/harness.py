"""Lockstep runs of the simulated plant against the flight core: the only place besides the CLI
where the world and the ground station's flight core meet."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from firmware_bridge.plant import Plant
from groundstation.flight.controller import Mode
from groundstation.flight.core import FlightCore

DT = 0.01

Hook = Callable[[float, Plant, FlightCore], None]


def run(plant: Plant, core: FlightCore, duration_s: float, hook: Hook | None = None, progress: Callable[[float], None] | None = None) -> None:
    """Step plant and flight core together for `duration_s`; `hook(t, plant, core)` runs each tick
    (missions, disturbances, measurements); `progress(fraction)` about ten times a second of wall."""
    steps = int(round(duration_s / DT))
    pwm = np.zeros((plant.n, 4))
    every = max(1, steps // 200)
    for k in range(steps):
        sample = plant.step(pwm, DT)
        if hook is not None:
            hook(plant.t, plant, core)
        pwm = core.step(sample)
        if progress is not None and k % every == 0:
            progress(k / steps)
    if progress is not None:
        progress(1.0)


def take_off(core: FlightCore, height_m: float, at: np.ndarray | None = None, yaw: float = 0.0) -> None:
    """Ask every vehicle to hold `height_m` above its start point."""
    sp = core.setpoints
    sp.mode[:] = Mode.HOLD
    sp.target[:, 0] = core.state.x if at is None else at[:, 0]
    sp.target[:, 1] = core.state.y if at is None else at[:, 1]
    sp.target[:, 2] = height_m
    sp.yaw[:] = yaw
