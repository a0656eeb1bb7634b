"""The station's vehicles (`serve --vehicles N`): the list, each with its id, colour, home and
status, the group commands (land, return, emergency stop) for several at once, and the fleet
survey (one survey split between several vehicles, its maps merged). Every
vehicle's own routes are the single vehicle's under /api/v1/vehicles/{vehicle_id}."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

from fastapi import Header, HTTPException, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response

from groundstation.adapters.recorder.check import LogError
from groundstation.adapters.recorder.fleet_report import fleet_report
from groundstation.adapters.recorder.library import listing
from groundstation.core.radio import RadioPlan
from groundstation.core.state_table import CommandRefused
from groundstation.service.api import fleet_survey
from groundstation.service.api.lease import LeaseRefused, pilot_among
from groundstation.service.api.models import (
    FleetSurveyIn,
    FleetSurveyOut,
    FleetVehicleOut,
    GroupIn,
    GroupOut,
    Problem,
)
from groundstation.service.api.routers import ERRORS, V1, router
from groundstation.service.api.routers.logs import JOB, as_job, log_of
from groundstation.service.api.station import Fleet, Station
from groundstation.service.session.boundary import FlightProcessError
from protocols.commands import EMERGENCY_STOP, LAND, RETURN_HOME, CommandSpec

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
    plans: tuple[RadioPlan, ...] = getattr(request.app.state, "radios", ())
    out = []
    for station in fleet:
        v, holder = station.vehicle, station.lease.holder
        plan = next((plan for plan in plans if v.id in plan.vehicles), None)
        out.append({"id": v.id, "colour": v.colour, "home_m": v.home_m, "path": f"{V1}/vehicles/{v.id}",
                    "pilot": None if holder is None else holder.pilot, "status": _status(station),
                    "radio": None if plan is None else radio_of(fleet, plan),
                    "pilot_lost": station.settings.session.pilot_lost})
    return out


def radio_of(fleet: Fleet, plan: RadioPlan) -> dict[str, Any]:
    """A shared radio as planned, and what its vehicles took of it over the last second."""
    return {"vehicles": list(plan.vehicles), "thermal_every": plan.thermal_every, "planned_share": plan.planned_share,
            "share": fleet.radio_taken(plan.vehicles)}


GROUP_COMMANDS = (LAND, RETURN_HOME, EMERGENCY_STOP)  # what a pilot asks of several vehicles at once
# (module-level: the endpoints are made in a function, and their annotations are read from here)
LeaseIds = Annotated[str | None, Header(description="the targets' pilot lease ids, comma-separated")]


def _one(station: Station, spec: CommandSpec, lease_ids: list[str]) -> dict[str, Any]:
    """One vehicle's part of a group command: carried out, or why not (its status)."""
    out: dict[str, Any] = {"vehicle": station.vehicle.id}
    try:
        by = pilot_among(station.lease, lease_ids)
        if station.flight is None:
            raise FlightProcessError("the flight session is not running")
        station.flight.command(spec.name, by)
        return out | {"ok": True, "status": 200, "state": station.flight.status().state, "detail": ""}
    except (LeaseRefused, CommandRefused) as exc:
        return out | {"ok": False, "status": exc.status, "state": None, "detail": exc.reason}
    except FlightProcessError as exc:
        return out | {"ok": False, "status": 503, "state": None, "detail": str(exc)}


def _group(spec: CommandSpec) -> Callable[..., JSONResponse]:
    def endpoint(request: Request, body: GroupIn | None = None, x_lease_id: LeaseIds = None) -> JSONResponse:
        fleet: Fleet = request.app.state.fleet
        targets = fleet.named(None if body is None else body.vehicles)
        lease_ids = [x.strip() for x in (x_lease_id or "").split(",") if x.strip()]
        results = [_one(station, spec, lease_ids) for station in targets]  # (every one tried, whatever the others did)
        ok = all(r["ok"] for r in results)
        detail = "; ".join(f"{r['vehicle']}: {r['detail']}" for r in results if not r["ok"])
        return JSONResponse({"ok": ok, "detail": detail, "results": results}, status_code=200 if ok else 409)
    return endpoint


for _spec in GROUP_COMMANDS:
    routes.add_api_route(
        f"/fleet/commands/{_spec.path}", _group(_spec), methods=["POST"], name=f"fleet_{_spec.route_name}",
        response_model=GroupOut, responses={409: {"model": GroupOut, "description": "a target refused: each named"}},
        description=f"{_spec.help} Every vehicle named (all, without a body) whose pilot lease is among "
        "X-Lease-Id's, each tried whatever the others did; 409 when one refused, each named with why.")


@routes.post("/fleet/survey", response_model=FleetSurveyOut,
             responses={409: {"model": FleetSurveyOut, "description": "a part did not start: it is left unflown"}})
def start_fleet_survey(request: Request, body: FleetSurveyIn, x_lease_id: LeaseIds = None) -> JSONResponse:
    """Split a stored mission's one survey between the vehicles, by equal flying time in strips
    across its transects, and start each vehicle on its part (X-Lease-Id: each one's lease).
    Refused before anything starts (403 a lease, 409 a vehicle not armed or holding, 422 a survey
    that cannot be split or parts that would pass closer than the separation)."""
    fleet: Fleet = request.app.state.fleet
    lease_ids = [x.strip() for x in (x_lease_id or "").split(",") if x.strip()]
    pilots = fleet_survey.pilots_of(fleet, body.vehicles, lease_ids)
    out = fleet_survey.start(fleet, body.mission_id, body.vehicles, pilots, body.override_energy)
    return JSONResponse({"ok": out.ok, "detail": out.detail, "mission_id": out.mission_id, "parts": out.parts},
                        status_code=200 if out.ok else 409)


def _named_log(fleet: Fleet, named: str) -> tuple[str, Path]:
    """The log `ID:NAME` names: a 422 for another form, 404 for an unknown vehicle or log."""
    vehicle_id, colon, name = named.partition(":")
    if not colon or not vehicle_id or not name:
        raise HTTPException(422, f"log={named!r}: a log is named by its vehicle and its name, ID:NAME "
                            "(b2:beavis-20261224-101500-flight.mcap)")
    return vehicle_id, log_of(fleet.get(vehicle_id), name)


def _newest_flights(fleet: Fleet) -> list[tuple[str, Path]]:
    """Each vehicle's newest finished flight log (one still being written has no summary yet; a
    vehicle that never flew is left out)."""
    out = []
    for station in fleet:
        log_dir = station.settings.log_dir
        flights = [] if log_dir is None or not log_dir.exists() else [
            log for log in listing(log_dir) if log.flight and log.finished]
        if flights:
            out.append((station.vehicle.id, log_of(station, flights[-1].name)))
    return out


@routes.get(
    "/fleet/report",
    response_class=HTMLResponse,
    responses={200: {"content": {"text/html": {}}, "description": "the fleet summary: one self-contained HTML page"},
               202: JOB, 404: {"model": Problem, "description": "an unknown vehicle or log, or no vehicle has flown"},
               422: {"model": Problem, "description": "a log not named ID:NAME, given twice, or not a flight's"},
               **ERRORS},
)
async def fleet_summary(
    request: Request,
    log: Annotated[list[str] | None, Query(description="a vehicle's log as ID:NAME (repeatable); default: each "
                                                       "vehicle's newest flight")] = None,
) -> Response:
    """The fleet summary of flights flown together, as `beavis-gs logs report LOG LOG ...` writes
    it: a row per vehicle, every track, and a fleet survey's merged maps and roof table. Taking
    longer than a moment: 202 and a job."""
    fleet: Fleet = request.app.state.fleet
    sources = [_named_log(fleet, each) for each in log] if log else _newest_flights(fleet)
    if not sources:
        raise HTTPException(404, "no vehicle has flown yet: a fleet summary needs a flight log of one")
    what = ", ".join(f"{vehicle}:{path.name}" for vehicle, path in sources)
    paths = [path for _, path in sources]

    def work() -> Response:
        try:
            return HTMLResponse(fleet_report(paths))
        except LogError as exc:
            detail = str(exc)
            for path in paths:  # (the station's folders are not the page's business)
                detail = detail.replace(str(path.parent) + "/", "")
            raise HTTPException(422, detail) from None

    return await as_job(fleet.first, request, "report", what, paths, work)
