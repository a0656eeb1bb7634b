"""The scheduling agreement: each class asked for per thread, said, and given back."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

from protocols.scheduling import FLIGHT_PRIORITY, VEHICLE_NICE, ordinary, raised, real_time

Class = tuple[int, int, int]  # (policy, real-time priority, nice)


def _class() -> Class:
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.getpriority(os.PRIO_PROCESS, 0)


def _in_a_thread(ask: Callable[[], str]) -> tuple[str, Class, Class]:
    """What `ask` said and got, then what `ordinary` gave back, on a thread of its own (a class set
    here stays on that thread)."""
    out: list[tuple[str, Class, Class]] = []

    def body() -> None:
        said = ask()
        got = _class()
        ordinary()
        out.append((said, got, _class()))

    t = threading.Thread(target=body)
    t.start()
    t.join()
    return out[0]


def test_the_flight_process_is_real_time_where_permitted_and_ordinary_gives_it_back() -> None:
    said, got, back = _in_a_thread(lambda: real_time(FLIGHT_PRIORITY))
    assert said in (f"SCHED_RR {FLIGHT_PRIORITY}", "nice -10", "normal")
    if said.startswith("SCHED_RR"):
        assert got[:2] == (os.SCHED_RR, FLIGHT_PRIORITY)
    assert back == (os.SCHED_OTHER, 0, max(0, back[2]))


def test_the_vehicle_is_ordinary_at_a_raised_nice_level() -> None:
    said, got, back = _in_a_thread(lambda: raised(VEHICLE_NICE))
    assert VEHICLE_NICE < 0 and said in (f"nice {VEHICLE_NICE}", "normal")
    if said != "normal":
        assert got == (os.SCHED_OTHER, 0, VEHICLE_NICE)
    assert back[:2] == (os.SCHED_OTHER, 0) and back[2] >= 0
    assert _class()[0] == os.SCHED_OTHER  # (this thread untouched)
