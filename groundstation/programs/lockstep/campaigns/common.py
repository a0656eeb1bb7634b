"""What the campaigns share: their wind, the hover height, and running two independent batches on
both cores."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

from firmware_bridge.wind import WindConfig

Progress = Callable[[float], None] | None
HOVER_HEIGHT_M = 1.5
A = TypeVar("A")
B = TypeVar("B")


def gusty(wind_mps: float) -> WindConfig:
    """Wind that never exceeds `wind_mps`: a steady quarter of it plus gusts up to the rest."""
    return WindConfig(steady_mps=0.25 * wind_mps, gust_max_mps=0.75 * wind_mps)



def beside(work: Callable[[], A], other: Callable[..., B], *args: object) -> tuple[A, B]:
    """`work()` here and `other(*args)` in a second process at the same time. The batches are
    independent and seeded, so the figures are those of running them one after the other, in
    about half the wall time on two cores (on one core they do run one after the other)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if cores < 2:
        return work(), other(*args)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        later = pool.submit(other, *args)
        return work(), later.result()


