"""What the API process keeps of each vehicle: its own bus, onto which the flight process's traffic
is published as it arrives (the recorder and the WebSocket clients subscribe there), the recent
session events, the pilot lease, the mission store, and the client of the flight session; and the
fleet of them, one per vehicle, when the station flies several."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterator

from groundstation.adapters.recorder.replay import Replay
from groundstation.core.bus import Bus
from groundstation.core.config import ServeSettings
from groundstation.core.mission.model import Mission
from groundstation.core.mission.store import MissionStore
from groundstation.core.vehicles import Vehicle, vehicle_of
from groundstation.service.api.jobs import Jobs
from groundstation.service.api.lease import Lease
from groundstation.service.session.boundary import FlightApi
from protocols.messages import LinkHealth, Message, MissionEdit, SessionEvent, severity_of
from protocols.states import EventKind, SessionState
from protocols.world import RoofOutline, load, outlines

EVENT_HISTORY = 500


class Station:
    def __init__(self, settings: ServeSettings, vehicle: Vehicle | None = None) -> None:
        self.settings = settings
        self.vehicle = vehicle or vehicle_of(1, settings.session.home_m)
        self.bus = Bus()
        self.lease = Lease()
        self.store = MissionStore(settings.data_dir / "missions")
        self.jobs = Jobs()
        self.events: deque[SessionEvent] = deque(maxlen=EVENT_HISTORY)
        self.flight: FlightApi | None = None  # set once the flight process answers
        self.replay: Replay | None = None  # set when the "flight" is a replay of a log
        self.mission_started_ns: int | None = None  # when its mission last started: in traffic, the later waits
        # The world's roofs as the station started with them: a world file edited (or broken) later
        # changes nothing the station says of the flight it was started for.
        world = settings.session.world
        self.world_roofs: tuple[RoofOutline, ...] = outlines(load(world)) if world else ()
        self.bus.on(SessionEvent, self.events.append)

    def receive(self, batch: list[tuple[str, Message]]) -> None:
        """A batch of the flight process's bus traffic (from the bridge's reader thread)."""
        for _topic, msg in batch:
            self.bus.publish(msg)

    def edited(self, action: str, mission_id: str, mission: Mission | None) -> None:
        """A change to the mission store, on the bus (so into the log)."""
        self.bus.publish(MissionEdit(t_ns=time.monotonic_ns(), mission_id=mission_id, action=action,
                                     mission_json=mission.model_dump_json() if mission is not None else ""))

    def pilot_gone(self, lease_id: str | None, why: str) -> None:
        """The page or connection holding lease `lease_id` went away: the lease is free at once (an
        observer may take over) and the session does its pilot-lost action. A lease that is no
        longer that one (released, or taken over) is left alone."""
        holder = self.lease.drop(lease_id)
        if holder is None:
            return
        self.note(f"the pilot's lease is free: {holder.pilot} {why}", holder.pilot, EventKind.LEASE)
        if self.flight is not None:
            try:
                self.flight.pilot_lost(holder.pilot, why)
            except Exception as exc:  # noqa: BLE001 - (the flight process restarting): said, never raised
                self.note(f"the pilot-lost action could not be started: {exc}", "station", EventKind.LEASE)

    def note(self, reason: str, by: str, kind: EventKind) -> None:
        """A session event of the API's own (a lease taken over), in whatever state the session is
        (disconnected until the flight process has said)."""
        last = self.bus.latest(SessionEvent)
        state = last.to_state if last else SessionState.DISCONNECTED
        self.bus.publish(SessionEvent(t_ns=time.monotonic_ns(), from_state=state, to_state=state, reason=reason, by=by,
                                      kind=kind, severity=severity_of(kind, state, reason)))


class UnknownVehicle(LookupError):
    """A vehicle id the fleet has not: the API answers 404 with `reason`."""

    def __init__(self, vehicle_id: str, known: list[str]) -> None:
        self.reason = f"no vehicle {vehicle_id!r} on this station (it flies {', '.join(known)})"
        self.status = 404
        super().__init__(self.reason)


class Fleet:
    """The stations of the fleet's vehicles, in order. The first answers the routes that name no
    vehicle (`/api/v1/vehicle`), as a single vehicle's station always has; the mission store is
    one directory that all of them share."""

    def __init__(self, stations: list[Station]) -> None:
        self._stations = {s.vehicle.id: s for s in stations}
        self.first = stations[0]

    def __iter__(self) -> Iterator[Station]:
        return iter(self._stations.values())

    def __len__(self) -> int:
        return len(self._stations)

    def get(self, vehicle_id: str | None) -> Station:
        """The vehicle's station; None: the first's. UnknownVehicle names an id it has not."""
        if vehicle_id is None:
            return self.first
        try:
            return self._stations[vehicle_id]
        except KeyError:
            raise UnknownVehicle(vehicle_id, list(self._stations)) from None

    def radio_taken(self, vehicles: tuple[str, ...]) -> float | None:
        """What `vehicles` took together of the radio they share over the last second (None
        until each has reported its link)."""
        healths = [self.get(v).bus.latest(LinkHealth) for v in vehicles]
        return None if any(h is None for h in healths) else round(sum(h.radio_share for h in healths if h), 4)

    def named(self, vehicles: list[str] | None) -> list[Station]:
        """The stations of `vehicles` (None: every one); UnknownVehicle names an id it has not."""
        return list(self) if vehicles is None else [self.get(v) for v in vehicles]
