"""Child processes a program starts (a benchmark's station, a campaign's pool workers) that die
with it: a program that is killed leaves nothing flying behind."""

from __future__ import annotations

import ctypes
import signal

PR_SET_PDEATHSIG = 1  # (linux/prctl.h)


def dies_with_parent() -> None:
    """In the child, before it works: SIGTERM when the process that started it dies (a station
    then stops as on Ctrl-C, its flight process and vehicle with it; a pool worker just ends)."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
