"""Who runs first when the cores are short: the agreement between the station's flight process
and the emulated vehicle, shared by both sides as the wire formats are.

On a busy 2-core machine the OS scheduler, not the GIL, decides when a 100 Hz tick runs. The
flight process (its control loop, link and recorder) runs ahead of everything; the emulated
vehicle, which stands for hardware with a processor of its own, runs below it and ahead of
ordinary programs; payloads that keep no deadline (the front camera's stream, the person
detector, the camera's renderer) run as ordinary threads, so that they never take a core from
either. Each falls back to a nice level, then to nothing, where the OS does not permit it.
"""

from __future__ import annotations

import os

FLIGHT_PRIORITY = 10  # SCHED_RR: the station's flight process
VEHICLE_PRIORITY = 5  # SCHED_RR: the emulated vehicle, below the loop it serves


def real_time(priority: int) -> str:
    """This thread, and every thread and process it starts later, at SCHED_RR `priority` (nice
    -10 or -5 where real time is not permitted); says which it got."""
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
        return f"SCHED_RR {priority}"
    except (AttributeError, PermissionError, OSError):
        pass
    nice = -10 if priority >= FLIGHT_PRIORITY else -5
    try:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
        return f"nice {nice}"
    except (AttributeError, PermissionError, OSError):
        return "normal"


def ordinary() -> None:
    """This thread (and what it starts later) back to the ordinary class, where it was raised."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        if os.getpriority(os.PRIO_PROCESS, 0) < 0:
            os.setpriority(os.PRIO_PROCESS, 0, 0)
    except (AttributeError, PermissionError, OSError):
        pass
