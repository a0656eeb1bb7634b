"""The pilot's commands (each needs the lease), one route per row of the table
(`protocols.commands`), and the pre-flight checklist. A command the session's state does not allow
is answered 409, naming the states it needs; so is an arm with a red item on the checklist,
naming the item. Two commands do something here before the session does: arm reads the
checklist, start fetches the stored mission and checks it against the fleet's traffic; every
other row is a generated route."""

from __future__ import annotations

import dataclasses
import inspect
import time
from collections.abc import Callable
from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel

from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.state_table import CommandRefused
from groundstation.service.api.deps import FleetDep, FlightApiDep, Pilot, StationDep
from groundstation.service.api.models import CommandOut, PreflightOut, StartOut
from groundstation.service.api.preflight import preflight
from groundstation.service.api.routers import router
from groundstation.service.api.routers.missions import stored
from groundstation.service.api.station import Station
from groundstation.service.api.traffic import refuse_conflicts
from groundstation.service.session.boundary import FlightApi
from protocols.commands import ARM, COMMANDS, START_MISSION, CommandSpec, StartIn
from protocols.status import Preflight

routes = router("commands")


def done(flight: FlightApi, detail: str = "") -> CommandOut:
    """The answer to a command carried out: the state the session is in now."""
    return CommandOut(ok=True, state=flight.status().state, detail=detail)


def _checklist(station: Station, flight: FlightApi, mission_id: str | None) -> Preflight:
    return preflight(station, flight, None if mission_id is None else stored(station, mission_id))


@routes.get("/preflight", response_model=PreflightOut)
def get_preflight(flight: FlightApiDep, station: StationDep, mission_id: str | None = None) -> Preflight:
    """The checklist before arming: link, calibration, battery, the recorder and its disk, the
    thermal camera, and with `mission_id` the mission's geofence and energy check."""
    return _checklist(station, flight, mission_id)


def arm(flight: FlightApiDep, station: StationDep, by: Pilot, mission_id: str | None = None) -> CommandOut:
    if ARM.name in flight.status().allowed_commands:
        red = next((i for i in _checklist(station, flight, mission_id).items if i.required and not i.ok), None)
        if red is not None:
            raise CommandRefused(f"pre-flight check: {red.name}: {red.detail}")
    flight.command(ARM.name, by)
    return done(flight)


def start(body: StartIn, flight: FlightApiDep, station: StationDep, fleet: FleetDep, by: Pilot) -> StartOut:
    mission = stored(station, body.mission_id)
    if START_MISSION.name in flight.status().allowed_commands:  # (else the session says why not)
        refuse_conflicts(fleet, station, mission)
    check = flight.command(START_MISSION.name, by, mission=mission,
                           mission_id=body.mission_id, override_energy=body.override_energy)
    station.mission_started_ns = time.monotonic_ns()
    assert isinstance(check, EnergyEstimate)  # (what start_mission returns)
    return StartOut(ok=True, state=flight.status().state, detail=check.message, energy=dataclasses.asdict(check))


SPECIAL: dict[str, tuple[Callable[..., Any], type[BaseModel]]] = {
    ARM.name: (arm, CommandOut), START_MISSION.name: (start, StartOut)}


def generated(spec: CommandSpec) -> Callable[..., CommandOut]:
    """The route of a command that needs nothing of the API process: its body's fields to the handler."""
    def endpoint(flight: FlightApi, by: str, body: BaseModel | None = None) -> CommandOut:
        flight.command(spec.name, by, **({} if body is None else body.model_dump()))
        return done(flight)

    params = [inspect.Parameter("flight", inspect.Parameter.KEYWORD_ONLY, annotation=FlightApiDep),
              inspect.Parameter("by", inspect.Parameter.KEYWORD_ONLY, annotation=Pilot)]
    if spec.body is not None:
        params.insert(0, inspect.Parameter("body", inspect.Parameter.KEYWORD_ONLY, annotation=spec.body))
    endpoint.__signature__ = inspect.Signature(params, return_annotation=CommandOut)  # type: ignore[attr-defined]
    return endpoint


def command_routes() -> APIRouter:
    """A route per row of the table as it is now: POST /api/v1/commands/<path>."""
    made = router("commands")
    for spec in COMMANDS.values():
        endpoint, model = SPECIAL.get(spec.name) or (generated(spec), CommandOut)
        made.add_api_route(f"/commands/{spec.path}", endpoint, methods=["POST"], name=spec.route_name,
                             response_model=model, description=spec.help)
    return made
