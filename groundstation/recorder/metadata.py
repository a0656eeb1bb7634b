"""What a log file records about where it came from (MCAP metadata records): the station's
version, the link, the vehicle's parameters, and the mission a flight flew."""

from __future__ import annotations

from typing import Protocol

from groundstation.config import VERSION
from protocols.status import ParamInfo, VehicleSnapshot

Metadata = dict[str, dict[str, str]]


class Flight(Protocol):
    """What is asked of the flight session (the session itself, or the API's client of it)."""

    def status(self) -> VehicleSnapshot: ...
    def params(self) -> dict[str, ParamInfo]: ...


def station_metadata(flight: Flight | None) -> Metadata:
    meta = {"station": {"software": "beavis-gs", "version": VERSION}}
    if flight is not None:
        status = flight.status()
        meta["link"] = {"uri": status.link.uri, "emulated": str(status.emulated).lower()}
        meta["parameters"] = {p.name: "" if p.value is None else repr(p.value) for p in flight.params().values()}
    return meta


def mission_metadata(mission_id: str, mission_json: str) -> dict[str, str]:
    return {"id": mission_id, "mission": mission_json}
