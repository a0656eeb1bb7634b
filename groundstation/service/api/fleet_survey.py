"""A fleet survey started: a stored mission's survey split between vehicles of the fleet
(core/mission/fleet_survey.py), each part stored as a mission of its own beside a copy of the
whole (the map's mission, so a start of the same survey again is a new map), the parts' planned
tracks deconflicted before any starts (the strips begun together, and a part that would still
pass another too close waiting at its strip's start until the way is clear), then each started
as its vehicle's own mission would be (its pilot's lease, its pre-flight energy check). A part
that does not start, or whose vehicle is lost on the way, is left unflown: the merged map shows
its strip empty (the merge itself is core/mapping/live_survey.py's)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from groundstation.core.mission.fleet_survey import WAIT, part_missions, survey_time_s, synchronised, waiting
from groundstation.core.mission.model import Mission, MissionError
from groundstation.core.mission.separation import first_conflict, min_separation_m, planned
from groundstation.core.state_table import CommandRefused
from groundstation.service.api.lease import LeaseRefused, pilot_among
from groundstation.service.api.station import Fleet, Station
from groundstation.service.api.traffic import track_of
from groundstation.service.session.boundary import FlightProcessError
from protocols.commands import START_MISSION


@dataclass
class Started:
    """How a fleet survey's start went: the whole's id, and each part's vehicle, mission and outcome."""

    mission_id: str
    parts: list[dict[str, Any]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(p["started"] for p in self.parts)

    @property
    def detail(self) -> str:
        return "; ".join(f"{p['vehicle']}: {p['detail']}" for p in self.parts if not p["started"])


def start(fleet: Fleet, mission_id: str, vehicles: list[str] | None, pilots: dict[str, str],
          override_energy: bool = False) -> Started:
    """The survey of `mission_id` split between `vehicles` (None: all) and started. `pilots`: each
    target's pilot, its lease already checked. CommandRefused (409, 422) before anything is stored
    or started when a vehicle cannot start a mission, the survey cannot be split, or no wait keeps
    two parts the separation apart."""
    first = fleet.first
    try:
        mission = first.store.get(mission_id)
    except KeyError:
        raise CommandRefused(f"no mission {mission_id!r}", 404) from None
    except MissionError as exc:
        raise CommandRefused(f"stored mission {mission_id} no longer validates: {exc}", 409) from None
    targets = fleet.named(vehicles)
    if len({t.vehicle.id for t in targets}) != len(targets):
        raise CommandRefused("a vehicle is named twice: each flies one part", 422)
    here = {t.vehicle.id: _ready(t) for t in targets}
    whole = mission.model_copy(update={"name": f"{mission.name or 'survey'} · fleet of {len(targets)}"[:120]})
    try:
        parts = part_missions(whole, "pending", [(v, (p[0], p[1])) for v, p in here.items()],
                              first.settings.session.profile)
    except MissionError as exc:
        raise CommandRefused(f"the survey cannot be split: {exc}", 422) from None
    parts = _deconflicted(fleet, parts, here)
    run_id = first.store.create(whole)
    first.edited("created", run_id, whole)
    out = Started(run_id)
    for pending in parts:
        assert pending.part_of is not None
        whose = pending.part_of.model_copy(update={"mission_id": run_id})
        part = pending.model_copy(update={"part_of": whose})
        station = fleet.get(whose.vehicle)
        part_id = station.store.create(part)
        station.edited("created", part_id, part)
        row: dict[str, Any] = {"vehicle": station.vehicle.id, "mission_id": part_id, "part": whose.part,
                               "polygon": part.surveys[0].polygon,
                               "survey_time_s": round(survey_time_s(part.surveys[0]), 1)}
        try:
            assert station.flight is not None
            station.flight.command(START_MISSION.name, pilots[station.vehicle.id], mission=part, mission_id=part_id,
                                   override_energy=override_energy)
            station.mission_started_ns = time.monotonic_ns()
            out.parts.append(row | {"started": True, "status": 200, "detail": ""})
        except CommandRefused as exc:
            out.parts.append(row | {"started": False, "status": exc.status, "detail": f"left unflown: {exc.reason}"})
        except (AssertionError, FlightProcessError) as exc:
            out.parts.append(row | {"started": False, "status": 503, "detail": f"left unflown: {exc}"})
    return out


def _ready(station: Station) -> tuple[float, float, float]:
    """Where a target stands, once it is known able to start a mission (armed, or holding)."""
    try:
        status = None if station.flight is None else station.flight.status()
    except FlightProcessError:
        status = None
    if status is None:
        raise CommandRefused(f"{station.vehicle.id} does not answer: its flight process is restarting", 503)
    if START_MISSION.name not in status.allowed_commands:
        raise CommandRefused(f"{station.vehicle.id} is {status.state.replace('_', ' ')}: a part starts armed or "
                             "holding", 409)
    x, y, z = status.position_m
    return (x, y, z)


HOLD_STEP_S = 2.0  # a part that would pass too close to another waits at its strip this much longer each try
HOLD_MAX_S = 120.0


def _deconflicted(fleet: Fleet, parts: list[Mission], here: dict[str, tuple[float, float, float]]) -> list[Mission]:
    """The parts begun together (`synchronised`), then each that would still pass a part before
    it, or a vehicle flying none, closer than the separation made to wait longer at its strip's
    start (in HOLD_STEP_S steps); 422 at the first place and time that no wait up to HOLD_MAX_S clears."""
    first = fleet.first
    profile, roofs = first.settings.session.profile, first.world_roofs
    min_m = min_separation_m(first.settings.balloon_diameter_m)
    fixed = [(other.vehicle.id, track_of(other)) for other in fleet if other.vehicle.id not in here]
    out = []
    for part in synchronised(parts, here, profile, roofs):
        assert part.part_of is not None
        vehicle, held_s = part.part_of.vehicle, part.waypoints[WAIT].hold_s
        first_seen = None
        for extra in np.arange(0.0, HOLD_MAX_S + HOLD_STEP_S / 2, HOLD_STEP_S):
            candidate = waiting(part, held_s + float(extra))
            track = planned(candidate, here[vehicle], profile=profile, roofs=roofs)
            conflict = next(((other, c) for other, t in fixed if (c := first_conflict(track, t, min_m)) is not None),
                            None)
            if conflict is None:
                fixed.append((vehicle, track))
                out.append(candidate)
                break
            first_seen = first_seen or conflict
        else:
            assert first_seen is not None
            other, c = first_seen
            raise CommandRefused(f"the fleet survey cannot start: {c.says(vehicle, other, min_m)}, and waiting up "
                                 f"to {HOLD_MAX_S:.0f} s at its strip does not clear it", 422)
    return out


def pilots_of(fleet: Fleet, vehicles: list[str] | None, lease_ids: list[str]) -> dict[str, str]:
    """Each target's pilot by the lease among `lease_ids` it holds; LeaseRefused for the first without."""
    out = {}
    for station in fleet.named(vehicles):
        try:
            out[station.vehicle.id] = pilot_among(station.lease, lease_ids)
        except LeaseRefused as exc:
            raise LeaseRefused(f"{station.vehicle.id}: {exc.reason}", exc.status) from None
    return out
