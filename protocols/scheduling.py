"""Who runs first when the cores are short: the agreement between the station's flight process
and the emulated vehicle, shared by both sides as the wire formats are.

On a busy 2-core machine the OS scheduler, not the GIL, decides when a 100 Hz tick runs. The
flight process runs ahead of everything, in the real-time class. The emulated vehicle, which
stands for hardware with a processor of its own, runs in the ordinary class at a raised nice
level: three times an ordinary process's share, so that a busy program beside it does not starve
its clock, without taking a core from anyone outright (in the real-time class, below the flight
process, it made the browser's tracking test fail twice in two runs alone; ordinary or raised,
it passed). The emulated camera's renderer, a process that keeps no deadline, is ordinary.

A class is a whole process's: a thread of lower class holding a process's GIL, preempted, would
hold up the loop behind it (the person detector tried so made frames 7 times slower and lost its
target, docs/BENCHMARKS.md). Each falls back to less where the OS does not permit it.
"""

from __future__ import annotations

import os

FLIGHT_PRIORITY = 10  # SCHED_RR: the station's flight process
VEHICLE_NICE = -5  # the emulated vehicle: ordinary class, three times an ordinary share


def real_time(priority: int) -> str:
    """This thread, and every thread and process it starts later, at SCHED_RR `priority` (nice
    -10 where real time is not permitted); says which it got."""
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
        return f"SCHED_RR {priority}"
    except (AttributeError, PermissionError, OSError):
        return raised(-10)


def raised(nice: int) -> str:
    """This thread, and what it starts later, in the ordinary class at `nice` (below 0 needs
    root or CAP_SYS_NICE); says which it got."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.setpriority(os.PRIO_PROCESS, 0, nice)
        return f"nice {nice}"
    except (AttributeError, PermissionError, OSError):
        return "normal"


def ordinary() -> None:
    """This process's thread (and what it starts later) back to the ordinary class at nice 0,
    where it was raised: for a process started by one that runs ahead."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        if os.getpriority(os.PRIO_PROCESS, 0) < 0:
            os.setpriority(os.PRIO_PROCESS, 0, 0)
    except (AttributeError, PermissionError, OSError):
        pass
