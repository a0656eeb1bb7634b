"""The pilot lease: one pilot at a time may command the vehicle; everyone else observes."""

from __future__ import annotations

import secrets
import threading
import time
from dataclasses import dataclass


class LeaseRefused(Exception):
    """`reason` says who holds the lease and what to do; `status` is the HTTP status (403: not the
    holder, 409: someone else holds it)."""

    def __init__(self, reason: str, status: int) -> None:
        super().__init__(reason)
        self.reason = reason
        self.status = status


@dataclass(frozen=True)
class Holder:
    pilot: str
    since_unix_s: float
    lease_id: str


class Lease:
    def __init__(self) -> None:
        self.holder: Holder | None = None
        self._lock = threading.Lock()

    def acquire(self, pilot: str, takeover: bool) -> tuple[Holder, str | None]:
        """The new holder, and whom it was taken from (None if nobody held it)."""
        with self._lock:
            held = self.holder
            if held is not None and not takeover:
                raise LeaseRefused(f"the pilot lease is held by {held.pilot!r} since {time.ctime(held.since_unix_s)}; "
                                   "ask them to release it, or acquire with takeover: true", 409)
            self.holder = Holder(pilot, time.time(), secrets.token_urlsafe(16))
            return self.holder, None if held is None else held.pilot

    def release(self, lease_id: str | None) -> None:
        with self._lock:
            if self.holder is None or not lease_id or not secrets.compare_digest(lease_id, self.holder.lease_id):
                raise LeaseRefused("that is not the current pilot lease", 403)
            self.holder = None

    def drop(self, lease_id: str | None) -> Holder | None:
        """Release `lease_id` if it is the current lease (its holder went away); who held it."""
        with self._lock:
            held = self.holder
            if held is None or not lease_id or not secrets.compare_digest(lease_id, held.lease_id):
                return None
            self.holder = None
            return held

    def check(self, lease_id: str | None) -> str:
        """The pilot `lease_id` belongs to, if it is the current lease."""
        with self._lock:
            if self.holder is None:
                raise LeaseRefused("control needs the pilot lease: POST /api/v1/lease first", 403)
            if not lease_id or not secrets.compare_digest(lease_id, self.holder.lease_id):
                raise LeaseRefused(f"the pilot lease is held by {self.holder.pilot!r}; you may observe, or take over "
                                   "with POST /api/v1/lease {\"takeover\": true}", 403)
            return self.holder.pilot


def pilot_among(lease: Lease, lease_ids: list[str]) -> str:
    """The pilot whose lease of this vehicle is among `lease_ids` (a pilot of several vehicles
    sends them all); LeaseRefused, the last refusal's, otherwise."""
    refused = LeaseRefused("control needs the vehicle's pilot lease in X-Lease-Id", 403)
    for lease_id in lease_ids:
        try:
            return lease.check(lease_id)
        except LeaseRefused as exc:
            refused = exc
    raise refused
