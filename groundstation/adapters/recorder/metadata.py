"""What a log file records about where it came from (MCAP metadata records): the station's
version, the link, the vehicle's parameters, and the mission a flight flew."""

from __future__ import annotations

from groundstation.core.config import VERSION
from protocols.status import ParamInfo, VehicleSnapshot

Metadata = dict[str, dict[str, str]]


def station_metadata(status: VehicleSnapshot | None = None, params: dict[str, ParamInfo] | None = None) -> Metadata:
    """The station's version, and with the vehicle's `status` and `params` its link and parameters."""
    meta = {"station": {"software": "beavis-gs", "version": VERSION}}
    if status is not None:
        meta["link"] = {"uri": status.link.uri, "emulated": str(status.emulated).lower()}
    if params is not None:
        meta["parameters"] = {p.name: "" if p.value is None else repr(p.value) for p in params.values()}
    return meta


def mission_metadata(mission_id: str, mission_json: str) -> dict[str, str]:
    return {"id": mission_id, "mission": mission_json}
