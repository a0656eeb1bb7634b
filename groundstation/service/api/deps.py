"""The API's dependencies: the bearer token, the pilot lease, and the station's parts, as FastAPI
injects them into the routers."""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Request, WebSocket
from starlette.requests import HTTPConnection

from groundstation.service.api.station import Fleet, Station
from groundstation.service.session.boundary import FlightApi


def station_of(conn: HTTPConnection) -> Station:
    """The station of the vehicle the path names (`/api/v1/vehicles/{vehicle_id}/...`), else the
    fleet's first; UnknownVehicle (404) for an id the fleet has not."""
    fleet: Fleet = conn.app.state.fleet
    return fleet.get(conn.path_params.get("vehicle_id"))


def get_station(request: Request) -> Station:
    return station_of(request)


def get_fleet(request: Request) -> Fleet:
    fleet: Fleet = request.app.state.fleet
    return fleet


FleetDep = Annotated[Fleet, Depends(get_fleet)]


StationDep = Annotated[Station, Depends(get_station)]


def authorized(station: Station, authorization: str | None) -> bool:
    token = station.settings.token
    if token is None:
        return True
    scheme, _, given = (authorization or "").partition(" ")
    return scheme.lower() == "bearer" and secrets.compare_digest(given.strip().encode(), token.encode())


BROWSER_COOKIE = "beavis_token"  # what a browser that opened /?token= carries instead of the header


def _tokens_station(conn: HTTPConnection) -> Station:
    """The station whose settings hold the token: the first's (one token for the whole fleet), so
    that a caller without it learns nothing, not even which vehicles there are."""
    fleet: Fleet = conn.app.state.fleet
    return fleet.first


def auth(request: HTTPConnection, authorization: Annotated[str | None, Header()] = None) -> None:
    """The bearer token, or the browser's cookie of it (a download link can set no header)."""
    station = _tokens_station(request)
    cookie = request.cookies.get(BROWSER_COOKIE)
    if not authorized(station, authorization) and not (cookie and authorized(station, f"Bearer {cookie}")):
        raise HTTPException(401, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"})


def ws_authorized(ws: WebSocket, token: str | None) -> bool:
    """The WebSocket takes the token as a header or, for browsers (which cannot set one), ?token=
    or the station's page's cookie of it (the guard has checked the Origin by then)."""
    station = _tokens_station(ws)
    cookie = ws.cookies.get(BROWSER_COOKIE)
    return (authorized(station, ws.headers.get("authorization") or (f"Bearer {token}" if token else None))
            or bool(cookie and authorized(station, f"Bearer {cookie}")))


def pilot(station: StationDep,
          x_lease_id: Annotated[str | None, Header(description="the lease_id from POST /api/v1/lease")] = None) -> str:
    """The pilot holding the lease this call carries (LeaseRefused otherwise)."""
    return station.lease.check(x_lease_id)


def get_flight(station: StationDep) -> FlightApi:
    if station.flight is None:
        raise HTTPException(503, "the flight session is not running")
    return station.flight


Pilot = Annotated[str, Depends(pilot)]
FlightApiDep = Annotated[FlightApi, Depends(get_flight)]
