"""The fleet's traffic. Before a mission starts: its track against every other vehicle's (the
one it flies, or where it stands), refused 422 at the first place and time they would come closer
than the minimum separation, naming both vehicles (core/mission/separation.py). In flight: the
later vehicle waits for the other to pass (`TrafficMonitor`). A single vehicle has no traffic."""

from __future__ import annotations

import dataclasses
import logging
import threading

from groundstation.core.mission.model import Mission, MissionError
from groundstation.core.mission.separation import Track, first_conflict, held, min_separation_m, planned
from groundstation.core.state_table import CommandRefused
from groundstation.service.api.station import Fleet, Station
from groundstation.service.session.boundary import FlightProcessError
from protocols.states import EventKind, SessionState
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
        conflict = first_conflict(mine, track_of(other), min_m)
        if conflict is not None:
            raise CommandRefused(conflict.says(station.vehicle.id, other.vehicle.id, min_m), 422)


def track_of(station: Station) -> Track:
    """Where another vehicle will be: its mission's rest from where it is, or where it is."""
    try:
        status: VehicleSnapshot | None = None if station.flight is None else station.flight.status()
    except FlightProcessError:
        status = None
    if status is None:
        raise CommandRefused(f"{station.vehicle.id} does not answer: where it flies is unknown", 503)
    return _where(station, status)


LOOK_AHEAD_S = 3.0  # a vehicle waits when it would come too close within this: 1.5 m at 0.5 m/s
EVERY_S = 0.25  # the fleet's traffic judged this often
CLEAR_MARGIN_M = 0.1  # a waiting vehicle goes on once its way is clear by this much more: no stop-go at the edge


class TrafficMonitor:
    """The separation held in flight: a vehicle on a mission that would come closer than the
    separation to another within LOOK_AHEAD_S is paused ("the later vehicle waits": every vehicle
    not on a mission, and every mission started earlier, goes first), and resumed once its way
    is clear. Each wait and its end is a session event of kind traffic."""

    def __init__(self, fleet: Fleet) -> None:
        self.fleet = fleet
        self.waiting: dict[str, str] = {}  # a paused vehicle's id: the one it waits for
        self._last: dict[str, VehicleSnapshot] = {}  # each vehicle as it last answered
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="traffic", daemon=True)

    def start(self) -> TrafficMonitor:
        """Judged every EVERY_S on a thread of its own until `close`."""
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while not self._stop.wait(EVERY_S):
            try:
                self.judge()
            except Exception as exc:  # noqa: BLE001 - (a call failing mid-judgement): judged again next time
                logging.getLogger(__name__).warning("traffic not judged: %s", exc)

    def judge(self) -> None:
        """One look at the fleet: who must wait, and who may go on."""
        now: dict[str, tuple[Station, VehicleSnapshot]] = {}
        for each in self.fleet:
            status = self._status(each)
            if status is not None:
                now[each.vehicle.id] = (each, status)
        flying = sorted((s for s, st in now.values() if st.state == SessionState.MISSION or s.vehicle.id in
                         self.waiting), key=lambda s: s.mission_started_ns or 0)
        for k, station in enumerate(flying):
            vid, status = station.vehicle.id, now[station.vehicle.id][1]
            if vid in self.waiting and status.state != SessionState.HOLDING:
                del self.waiting[vid]  # (the pilot took it on, or it ended)
                continue
            mine = _rest(station, status)
            if mine is None:
                continue
            first = flying[:k]  # (started before it), and every vehicle on no mission
            ahead = [(s, st) for s, st in now.values() if s is not station and (s in first or s not in flying)]
            self._decide(station, status, mine, ahead)

    def _status(self, station: Station) -> VehicleSnapshot | None:
        """How a vehicle stands. One whose flight process does not answer (restarting) is held
        where it was last seen, as its vehicle floats there, and waits for nobody: the others
        are judged on without it."""
        try:
            status = None if station.flight is None else station.flight.status()
        except FlightProcessError:
            status = None
        vid = station.vehicle.id
        if status is not None:
            self._last[vid] = status
            return status
        self.waiting.pop(vid, None)
        last = self._last.get(vid)
        return None if last is None else dataclasses.replace(last, state=SessionState.HOLDING)

    def _decide(self, station: Station, status: VehicleSnapshot, mine: Track,
                ahead: list[tuple[Station, VehicleSnapshot]]) -> None:
        vid = station.vehicle.id
        min_m = min_separation_m(station.settings.balloon_diameter_m)
        clear_m = min_m + (CLEAR_MARGIN_M if vid in self.waiting else 0.0)
        for other, other_status in ahead:
            conflict = first_conflict(mine, _where(other, other_status), clear_m, LOOK_AHEAD_S)
            if conflict is None:
                continue
            if vid not in self.waiting and status.state == SessionState.MISSION:
                assert station.flight is not None
                station.flight.command("pause", "traffic")
                self.waiting[vid] = other.vehicle.id
                lost = (f" ({other.vehicle.id}'s link is lost: it is kept clear of where it was last seen)"
                        if other_status.state == SessionState.DISCONNECTED else "")
                station.note(f"waiting for {other.vehicle.id} to pass: {conflict.distance_m:.2f} m apart in "
                             f"{conflict.t_s:.1f} s (at least {min_m:.2f} m){lost}", "traffic", EventKind.TRAFFIC)
            return
        if vid in self.waiting:
            assert station.flight is not None
            station.flight.command("resume", "traffic")
            station.note(f"{self.waiting.pop(vid)} has passed: going on", "traffic", EventKind.TRAFFIC)


def _where(station: Station, status: VehicleSnapshot) -> Track:
    """Where a vehicle will be: the rest of the mission it flies, or where it is."""
    rest = _rest(station, status) if status.state == SessionState.MISSION else None
    return rest or held(status.position_m)


def _rest(station: Station, status: VehicleSnapshot) -> Track | None:
    """The rest of the mission a vehicle flies (or waits in), from where it is."""
    progress, pos = status.mission, status.position_m
    if progress is None or progress.mission_id is None:
        return None
    try:
        mission = station.store.get(progress.mission_id)
    except (KeyError, MissionError):
        return None
    return planned(mission, (pos[0], pos[1], pos[2]), from_leg=progress.leg, profile=station.settings.session.profile,
                   roofs=station.world_roofs)
