"""The scheduling agreement: the vehicle below the flight process, each class asked for per thread
and given back."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

from protocols.scheduling import FLIGHT_PRIORITY, VEHICLE_PRIORITY, ordinary, real_time

Classes = tuple[str, tuple[int, int, int], tuple[int, int, int]]


def _in_a_thread(body: Callable[[], Classes]) -> Classes:  # (a class set here stays on that thread only)
    out: list[Classes] = []
    t = threading.Thread(target=lambda: out.append(body()))
    t.start()
    t.join()
    return out[0]


def test_the_vehicle_runs_below_the_flight_process_and_ordinary_gives_the_class_back() -> None:
    assert 0 < VEHICLE_PRIORITY < FLIGHT_PRIORITY

    def body() -> Classes:
        got = real_time(VEHICLE_PRIORITY)
        raised = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.getpriority(os.PRIO_PROCESS, 0))
        ordinary()
        back = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.getpriority(os.PRIO_PROCESS, 0))
        return got, raised, back

    got, raised, back = _in_a_thread(body)
    assert got in (f"SCHED_RR {VEHICLE_PRIORITY}", "nice -5", "normal")
    if got.startswith("SCHED_RR"):
        assert raised[:2] == (os.SCHED_RR, VEHICLE_PRIORITY)
    elif got == "nice -5":
        assert raised[2] == -5
    assert back[:2] == (os.SCHED_OTHER, 0) and back[2] >= 0
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # (this thread untouched)
