"""What the station knows now: the vehicle, the link, the recent events, the topics, the loop."""

from __future__ import annotations

import dataclasses
import time
from typing import Annotated, Any

from fastapi import Query

from groundstation.service.api.deps import FlightApiDep, StationDep
from groundstation.service.api.models import LinkHealthOut, LoopStatsOut, SessionEventList, TopicOut, VehicleOut
from groundstation.service.api.routers import router
from protocols.messages import TOPICS, LinkHealth, json_schema, to_jsonable

routes = router("state")


@routes.get("/vehicle", response_model=VehicleOut)
def vehicle(flight: FlightApiDep, station: StationDep) -> dict[str, Any]:
    holder = station.lease.holder
    return dataclasses.asdict(flight.status()) | {"pilot": None if holder is None else holder.pilot}


@routes.get("/link", response_model=LinkHealthOut)
def link(flight: FlightApiDep, station: StationDep) -> Any:
    health = station.bus.latest(LinkHealth)
    return flight.status().link if health is None else to_jsonable(health)


@routes.get("/events", response_model=SessionEventList)
def events(station: StationDep, limit: Annotated[int, Query(ge=1, le=500)] = 100) -> list[dict[str, Any]]:
    """The most recent session events (transitions, faults, waypoints, battery, lease), oldest first."""
    wall = time.time() - time.monotonic_ns() / 1e9  # (event times are the monotonic clock's)
    return [to_jsonable(e) | {"unix_s": round(wall + e.t_ns / 1e9, 3)} for e in list(station.events)[-limit:]]


@routes.get("/topics", response_model=list[TopicOut])
def topics() -> list[dict[str, Any]]:
    return [{"topic": t, "schema": json_schema(cls)} for t, cls in sorted(TOPICS.items())]


@routes.get("/loop", response_model=LoopStatsOut)
def loop_stats(flight: FlightApiDep, window_s: Annotated[float, Query(gt=0, le=600)] = 60.0) -> Any:
    """The 100 Hz loop's health: telemetry-to-command latency over the last window_s."""
    return flight.loop_stats(window_s)
