"""Flight scenarios shared by the campaigns: take-off, waypoint patrols, and the evaluation that
reads the plant's truth (evaluation only: the flight core never sees it)."""

from __future__ import annotations

import numpy as np

from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore

CALIBRATE_S = 1.0  # on the floor, disarmed: the estimator learns the gyro and accelerometer biases


class Patrol:
    """Per vehicle: hold, or fly a loop of waypoints (advancing when the estimate is within reach).

    `hold` vehicles keep the first waypoint. Call `tick` each step (it writes the setpoints).
    """

    def __init__(self, core: FlightCore, waypoints: np.ndarray, hold: np.ndarray, *, start_s: float,
                 speed_mps: float | np.ndarray = 0.4, reach_m: float = 0.25, heading_free: np.ndarray | bool = False,
                 duty_cap: np.ndarray | float = 1.0) -> None:
        self.core = core
        self.wp = waypoints  # (n, k, 3)
        self.hold = hold
        self.idx = np.zeros(len(hold), dtype=int)
        self.start_s = start_s
        self.reach = reach_m
        self.rows = np.arange(len(hold))
        self.laps = np.zeros(len(hold), dtype=int)
        sp = core.setpoints
        sp.speed[:] = speed_mps
        sp.heading_free[:] = heading_free
        sp.duty_cap[:] = duty_cap
        self._started = False

    def tick(self, t: float) -> None:
        sp = self.core.setpoints
        if t < self.start_s:
            return
        flying = (sp.mode == Mode.HOLD) | (sp.mode == Mode.GOTO)
        if not self._started:
            self._started = True
            sp.mode[:] = np.where(self.hold, Mode.HOLD, Mode.GOTO)
        s = self.core.state
        tgt = self.wp[self.rows, self.idx]
        close = np.hypot(tgt[:, 0] - s.x, tgt[:, 1] - s.y) < self.reach
        advance = close & ~self.hold & flying
        if advance.any():
            nxt = self.idx + advance
            self.laps += nxt >= self.wp.shape[1]
            self.idx = nxt % self.wp.shape[1]
            tgt = self.wp[self.rows, self.idx]
        sp.target[:] = np.where(flying[:, None], tgt, sp.target)


def take_off_at(core: FlightCore, t: float, height_m: float) -> None:
    """From CALIBRATE_S on, hold `height_m` above the start point."""
    if abs(t - CALIBRATE_S) < 1e-9:
        sp = core.setpoints
        sp.mode[:] = Mode.HOLD
        sp.target[:, :2] = 0.0
        sp.target[:, 2] = height_m


def percentile(values: np.ndarray, q: float) -> float | None:
    """q-th percentile, or None for an empty set (JSON null: "no such trials")."""
    values = values[np.isfinite(values)]
    return None if values.size == 0 else round(float(np.percentile(values, q)), 3)
