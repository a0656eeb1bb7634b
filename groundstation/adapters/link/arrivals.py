"""When the vehicle's packets arrive, as opposed to when they are handled.

cflib reads the link in one thread (the driver's) and runs its callbacks in another; on a loaded
machine the second can run a second or more behind the first, and a link judged by when its
telemetry was handled then looks lost while its packets sit queued. cflib keeps no arrival time,
so the clock here stamps each packet as the driver's thread queues it: the link's loss detection
judges silence from that.
"""

from __future__ import annotations

import time
from typing import Any


class ArrivalClock:
    """The monotonic time the last packet arrived from the vehicle, on any port."""

    def __init__(self) -> None:
        self.last = time.monotonic()  # (one float, written by one thread: no lock needed)

    def reset(self) -> None:
        """Count from now (a new connection)."""
        self.last = time.monotonic()

    def watch(self, driver: Any) -> bool:
        """Stamp every packet `driver` (a cflib link driver) queues for cflib's handler thread from
        now on; False when it has no such queue (its packets are then judged as they are handled).
        (`Any`: cflib's drivers share no typed interface for their queue.)"""
        q = getattr(driver, "in_queue", None)
        if q is None or not callable(getattr(q, "put", None)):
            return False
        put = q.put

        def stamped(item: Any, *args: Any, **kwargs: Any) -> None:
            self.last = time.monotonic()
            put(item, *args, **kwargs)

        q.put = stamped
        return True
