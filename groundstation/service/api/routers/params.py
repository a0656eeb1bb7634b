"""The vehicle's parameters, as its TOC lists them; writing one needs the lease and a value its C
type can hold, and returns what the vehicle confirmed."""

from __future__ import annotations

from fastapi import HTTPException

from groundstation.service.api.deps import FlightApiDep, Pilot
from groundstation.service.api.models import ParamIn, ParamList, ParamOut
from groundstation.service.api.routers import router
from protocols.status import ParamInfo

routes = router("params")


@routes.get("/params", response_model=ParamList)
def params(flight: FlightApiDep) -> list[ParamInfo]:
    return list(flight.params().values())


@routes.get("/params/{name}", response_model=ParamOut)
def get_param(name: str, flight: FlightApiDep) -> ParamInfo:
    known = flight.params()
    if name not in known:
        raise HTTPException(404, f"the vehicle has no parameter {name!r}")
    return known[name]


@routes.put("/params/{name}", response_model=ParamOut)
def set_param(name: str, body: ParamIn, flight: FlightApiDep, by: Pilot) -> ParamInfo:
    flight.set_param(name, body.value)
    return get_param(name, flight)
