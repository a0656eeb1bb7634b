"""The pilot lease: who may command the vehicle. A takeover is published as a session event, so
the pilot it was taken from hears of it."""

from __future__ import annotations

from typing import Annotated

from fastapi import Header, Response

from groundstation.service.api.deps import StationDep
from groundstation.service.api.models import LeaseGrant, LeaseIn, LeaseOut
from groundstation.service.api.routers import router
from protocols.states import EventKind

routes = router("lease")


@routes.get("/lease", response_model=LeaseOut)
def get_lease(station: StationDep) -> LeaseOut:
    h = station.lease.holder
    return LeaseOut(held=False) if h is None else LeaseOut(held=True, pilot=h.pilot, since_unix_s=h.since_unix_s)


@routes.post("/lease", response_model=LeaseGrant)
def acquire_lease(body: LeaseIn, station: StationDep) -> LeaseGrant:
    h, previous = station.lease.acquire(body.pilot, body.takeover)
    if previous is not None:
        station.note(f"{body.pilot} took the pilot lease over from {previous}", body.pilot, EventKind.LEASE)
    return LeaseGrant(held=True, pilot=h.pilot, since_unix_s=h.since_unix_s, lease_id=h.lease_id)


@routes.delete("/lease", status_code=204)
def release_lease(station: StationDep, x_lease_id: Annotated[str | None, Header()] = None) -> Response:
    station.lease.release(x_lease_id)
    return Response(status_code=204)
