"""The station's vehicles (`serve --vehicles N`): the list, each with its id, colour, home and
status. Every vehicle's own routes are the single vehicle's under /api/v1/vehicles/{vehicle_id}."""

from __future__ import annotations

import dataclasses
from typing import Any

from fastapi import Request

from groundstation.service.api.models import FleetVehicleOut
from groundstation.service.api.routers import V1, router
from groundstation.service.api.station import Fleet, Station
from groundstation.service.session.boundary import FlightProcessError

routes = router("vehicles")
VEHICLE_PATH = "/vehicles/{vehicle_id}"  # the prefix of a vehicle's own routes, after /api/v1


def _status(station: Station) -> dict[str, Any] | None:
    try:
        return None if station.flight is None else dataclasses.asdict(station.flight.status())
    except FlightProcessError:  # (restarting): said as no status, never a 503 for the whole list
        return None


@routes.get("/vehicles", response_model=list[FleetVehicleOut])
def vehicles(request: Request) -> list[dict[str, Any]]:
    fleet: Fleet = request.app.state.fleet
    out = []
    for station in fleet:
        v, holder = station.vehicle, station.lease.holder
        out.append({"id": v.id, "colour": v.colour, "home_m": v.home_m, "path": f"{V1}/vehicles/{v.id}",
                    "pilot": None if holder is None else holder.pilot, "status": _status(station)})
    return out
