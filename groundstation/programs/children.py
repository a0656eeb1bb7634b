"""Child processes a program starts (a benchmark's station, a campaign's pool workers) that die
with it: a program that is killed leaves nothing flying behind."""

from __future__ import annotations

import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1  # (linux/prctl.h)


def dies_with_parent(parent: int | None = None) -> None:
    """In the child, before it works: SIGTERM when the process that started it dies (a station
    then stops as on Ctrl-C, its flight process and vehicle with it; a pool worker just ends).
    `parent`: the pid it was started by, for a child that gets here after starting up (a pool
    worker): one whose parent died meanwhile ends at once, as it would have been told to."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if parent is not None and os.getppid() != parent:
        os.kill(os.getpid(), signal.SIGTERM)
