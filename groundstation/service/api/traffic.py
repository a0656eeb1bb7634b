"""The fleet's traffic before a mission starts: the mission's track against every other
vehicle's (the one it flies, or where it stands), refused 422 at the first place and time they
would come closer than the minimum separation, naming both vehicles (core/mission/separation.py).
A single vehicle has no traffic."""

from __future__ import annotations

from groundstation.core.mission.model import Mission, MissionError
from groundstation.core.mission.separation import Track, first_conflict, held, min_separation_m, planned
from groundstation.core.state_table import CommandRefused
from groundstation.service.api.station import Fleet, Station
from groundstation.service.session.boundary import FlightProcessError
from protocols.states import SessionState
from protocols.status import VehicleSnapshot


def refuse_conflicts(fleet: Fleet, station: Station, mission: Mission) -> None:
    """CommandRefused (422) when `mission`, flown now by `station`'s vehicle, would pass another
    vehicle closer than the separation; 503 when another's whereabouts are unknown."""
    if len(fleet) == 1 or station.flight is None:
        return
    settings = station.settings
    min_m = min_separation_m(settings.balloon_diameter_m)
    here = station.flight.status().position_m
    mine = planned(mission, (here[0], here[1], here[2]), profile=settings.session.profile, roofs=station.world_roofs)
    for other in fleet:
        if other is station:
            continue
        conflict = first_conflict(mine, _track(other), min_m)
        if conflict is not None:
            raise CommandRefused(conflict.says(station.vehicle.id, other.vehicle.id, min_m), 422)


def _track(station: Station) -> Track:
    """Where another vehicle will be: its mission's rest from where it is, or where it is."""
    try:
        status: VehicleSnapshot | None = None if station.flight is None else station.flight.status()
    except FlightProcessError:
        status = None
    if status is None:
        raise CommandRefused(f"{station.vehicle.id} does not answer: where it flies is unknown", 503)
    progress, pos = status.mission, status.position_m
    if status.state == SessionState.MISSION and progress is not None and progress.mission_id is not None:
        try:
            mission = station.store.get(progress.mission_id)
        except (KeyError, MissionError):
            return held(pos)
        return planned(mission, (pos[0], pos[1], pos[2]), from_leg=progress.leg,
                       profile=station.settings.session.profile, roofs=station.world_roofs)
    return held(pos)
