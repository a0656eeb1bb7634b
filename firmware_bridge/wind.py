"""Wind: a steady component plus discrete gusts, and the yaw and vertical pushes a gust gives a balloon.

Gusts follow the "1 - cos" shape of aviation gust models: they build up over a rise time rather than
arriving as steps, which is what separates them from a motor that stops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Gust:
    """One scripted gust with the 1 - cos profile, the same for every vehicle."""

    start_s: float
    duration_s: float
    velocity_mps: tuple[float, float, float]
    yaw_accel: float = 0.0  # rad/s^2 at the peak


@dataclass(frozen=True)
class WindConfig:
    steady_mps: float = 0.0  # magnitude of the steady wind (random direction per vehicle)
    gust_max_mps: float = 0.0  # peak gust speed on top of the steady wind
    gust_mean_gap_s: float = 6.0  # mean calm time between gusts
    gust_duration_s: tuple[float, float] = (1.5, 5.0)
    gust_yaw_mps2_per_mps: float = 0.05  # peak yaw acceleration (rad/s^2) per m/s of gust
    gust_vertical_ratio: float = 0.1  # vertical gust speed as a fraction of the horizontal
    scripted: tuple[Gust, ...] = ()


class Wind:
    """Wind velocity (earth frame) and gust yaw acceleration for N vehicles."""

    def __init__(self, cfg: WindConfig, n: int, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        heading = rng.uniform(0, 2 * np.pi, n)
        self.steady = np.zeros((n, 3))
        self.steady[:, 0] = cfg.steady_mps * np.cos(heading)
        self.steady[:, 1] = cfg.steady_mps * np.sin(heading)
        self.velocity = self.steady.copy()
        self.yaw_accel = np.zeros(n)
        self._start = np.full(n, np.inf)
        self._dur = np.ones(n)
        self._vec = np.zeros((n, 3))
        self._yaw = np.zeros(n)
        self._next_check = 0.0
        if cfg.gust_max_mps > 0:
            self._schedule(np.ones(n, dtype=bool), 0.0)

    def _schedule(self, which: np.ndarray, t: float) -> None:
        """Draw the next gust for the vehicles in `which`."""
        cfg, rng, k = self.cfg, self.rng, int(which.sum())
        if k == 0:
            return
        ang = rng.uniform(0, 2 * np.pi, k)
        amp = cfg.gust_max_mps * np.sqrt(rng.uniform(0.05, 1.0, k))
        vec = np.stack([amp * np.cos(ang), amp * np.sin(ang), cfg.gust_vertical_ratio * amp * rng.uniform(-1, 1, k)], 1)
        self._start[which] = t + rng.exponential(cfg.gust_mean_gap_s, k)
        self._dur[which] = rng.uniform(*cfg.gust_duration_s, k)
        self._vec[which] = vec
        self._yaw[which] = cfg.gust_yaw_mps2_per_mps * amp * rng.uniform(-1, 1, k)

    def step(self, t: float) -> None:
        """Update the wind at time t."""
        if self.cfg.scripted:
            self.velocity = self.steady.copy()
            self.yaw_accel = np.zeros_like(self.yaw_accel)
            for g in self.cfg.scripted:
                g_phase = (t - g.start_s) / g.duration_s
                if 0.0 < g_phase < 1.0:
                    shape = 0.5 * (1.0 - np.cos(2 * np.pi * g_phase))
                    self.velocity = self.velocity + shape * np.asarray(g.velocity_mps)
                    self.yaw_accel = self.yaw_accel + shape * g.yaw_accel
            if self.cfg.gust_max_mps <= 0:
                return
        elif self.cfg.gust_max_mps <= 0:
            return
        phase = (t - self._start) / self._dur
        active = (phase > 0.0) & (phase < 1.0)
        shape = np.where(active, 0.5 * (1.0 - np.cos(2 * np.pi * np.minimum(np.maximum(phase, 0.0), 1.0))), 0.0)
        base_v = self.velocity if self.cfg.scripted else self.steady
        base_yaw: np.ndarray | float = self.yaw_accel if self.cfg.scripted else 0.0
        self.velocity = base_v + shape[:, None] * self._vec
        self.yaw_accel = base_yaw + shape * self._yaw
        if t >= self._next_check:  # reschedule finished gusts a few times a second, not every step
            self._next_check = t + 0.25
            self._schedule(np.asarray(phase >= 1.0), t)
