"""The stored missions: create, read, replace, delete, import and export the mission file, and the
pre-flight energy check against the battery as it is now."""

from __future__ import annotations

from typing import Any

from fastapi import HTTPException, Request, Response

from groundstation.core.mission.model import Mission, MissionError, parse_mission
from groundstation.service.api.deps import FlightApiDep, StationDep
from groundstation.service.api.models import EnergyOut, MissionListItem, MissionRecord
from groundstation.service.api.routers import ERRORS, router
from groundstation.service.api.station import Station

routes = router("missions")


def stored(station: Station, mission_id: str) -> Mission:
    try:
        return station.store.get(mission_id)
    except KeyError:
        raise HTTPException(404, f"no mission {mission_id!r}") from None
    except MissionError as exc:
        raise HTTPException(409, f"stored mission {mission_id} no longer validates: {exc}") from None


@routes.get("/missions", response_model=list[MissionListItem])
def list_missions(station: StationDep) -> list[MissionListItem]:
    return [
        MissionListItem(
            id=i, name=m.name if m else "", waypoints=len(m.waypoints) if m else 0, valid=m is not None, error=e
        )
        for i, m, e in station.store.list()
    ]


@routes.post("/missions", response_model=MissionRecord, status_code=201)
def create_mission(mission: Mission, station: StationDep) -> MissionRecord:
    mission_id = station.store.create(mission)
    station.edited("created", mission_id, mission)
    return MissionRecord(id=mission_id, mission=mission)


@routes.post(
    "/missions/import",
    response_model=MissionRecord,
    status_code=201,
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": Mission.model_json_schema()}}}
    },
)
async def import_mission(request: Request, station: StationDep) -> MissionRecord:
    """A mission file as the request body, checked as strictly as any other; stored under a new id."""
    body = await request.body()
    try:
        mission = parse_mission(body)
    except MissionError as exc:
        raise HTTPException(422, str(exc)) from None
    mission_id = station.store.create(mission)
    station.edited("imported", mission_id, mission)
    return MissionRecord(id=mission_id, mission=mission)


@routes.get("/missions/{mission_id}", response_model=Mission)
def get_mission(mission_id: str, station: StationDep) -> Mission:
    return stored(station, mission_id)


@routes.get(
    "/missions/{mission_id}/export",
    response_class=Response,
    responses={200: {"content": {"application/json": {}}, "description": "the mission file"}, **ERRORS},
)
def export_mission(mission_id: str, station: StationDep) -> Response:
    m = stored(station, mission_id)
    return Response(
        m.model_dump_json(indent=2),
        media_type="application/json",
        headers={"Content-Disposition": f'attachment; filename="mission-{mission_id}.json"'},
    )


@routes.put("/missions/{mission_id}", response_model=MissionRecord)
def put_mission(mission_id: str, mission: Mission, station: StationDep) -> MissionRecord:
    try:
        station.store.put(mission_id, mission)
    except KeyError:
        raise HTTPException(404, f"no mission {mission_id!r}") from None
    station.edited("replaced", mission_id, mission)
    return MissionRecord(id=mission_id, mission=mission)


@routes.delete("/missions/{mission_id}", status_code=204)
def delete_mission(mission_id: str, station: StationDep) -> Response:
    try:
        station.store.delete(mission_id)
    except KeyError:
        raise HTTPException(404, f"no mission {mission_id!r}") from None
    station.edited("deleted", mission_id, None)
    return Response(status_code=204)


@routes.get("/missions/{mission_id}/energy", response_model=EnergyOut)
def mission_energy(mission_id: str, station: StationDep, flight: FlightApiDep) -> Any:
    """The pre-flight energy check against the battery as it is now."""
    return flight.check_mission(stored(station, mission_id))
