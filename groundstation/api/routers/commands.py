"""The pilot's commands (each needs the lease), and the pre-flight checklist. A command the
session's state does not allow is answered 409, naming the states it needs; so is an arm with a
red item on the checklist, naming the item."""

from __future__ import annotations

import dataclasses

from groundstation.api.deps import FlightApiDep, Pilot, StationDep
from groundstation.api.models import CommandOut, PreflightOut, StartIn, StartOut, TakeoffIn, TrackIn
from groundstation.api.preflight import preflight
from groundstation.api.routers import router
from groundstation.api.routers.missions import stored
from groundstation.api.station import Station
from groundstation.session.process import FlightApi
from groundstation.session.states import CommandRefused
from groundstation.tracking.follow import FollowSettings, TrackStart
from protocols.status import Preflight

api = router("commands")


def done(flight: FlightApi, detail: str = "") -> CommandOut:
    """The answer to a command carried out: the state the session is in now."""
    return CommandOut(ok=True, state=flight.status().state, detail=detail)


def _checklist(station: Station, flight: FlightApi, mission_id: str | None) -> Preflight:
    return preflight(station, flight, None if mission_id is None else stored(station, mission_id))


@api.get("/preflight", response_model=PreflightOut)
def get_preflight(flight: FlightApiDep, station: StationDep, mission_id: str | None = None) -> Preflight:
    """The checklist before arming: link, calibration, battery, the recorder and its disk, the
    thermal camera, and with `mission_id` the mission's geofence and energy check."""
    return _checklist(station, flight, mission_id)


@api.post("/commands/arm", response_model=CommandOut)
def arm(flight: FlightApiDep, station: StationDep, by: Pilot, mission_id: str | None = None) -> CommandOut:
    """Arm, once every required item of the pre-flight checklist (`mission_id`: also the mission's)
    is green; refused naming the first red one."""
    if "arm" in flight.status().allowed_commands:
        red = next((i for i in _checklist(station, flight, mission_id).items if i.required and not i.ok), None)
        if red is not None:
            raise CommandRefused(f"pre-flight check: {red.name}: {red.detail}")
    flight.arm(by)
    return done(flight)


@api.post("/commands/disarm", response_model=CommandOut)
def disarm(flight: FlightApiDep, by: Pilot) -> CommandOut:
    flight.disarm(by)
    return done(flight)


@api.post("/commands/takeoff", response_model=CommandOut)
def takeoff(body: TakeoffIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Take off to height_m above the floor and hold there."""
    flight.takeoff(body.height_m, by)
    return done(flight)


@api.post("/commands/start", response_model=StartOut)
def start(body: StartIn, flight: FlightApiDep, station: StationDep, by: Pilot) -> StartOut:
    """Start a stored mission (from the floor, armed, or from a hold); refused when the pre-flight
    energy check fails unless override_energy."""
    check = flight.start_mission(stored(station, body.mission_id), body.mission_id, body.override_energy, by)
    return StartOut(ok=True, state=flight.status().state, detail=check.message, energy=dataclasses.asdict(check))


@api.post("/commands/pause", response_model=CommandOut)
def pause(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Hold where it is; resume continues."""
    flight.pause(by)
    return done(flight)


@api.post("/commands/resume", response_model=CommandOut)
def resume(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Continue a paused mission."""
    flight.resume(by)
    return done(flight)


@api.post("/commands/skip", response_model=CommandOut)
def skip(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """On to the next waypoint."""
    flight.skip(by)
    return done(flight)


@api.post("/commands/track", response_model=CommandOut)
def track(body: TrackIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Follow a person the front camera sees (from a hold or a mission, which it pauses): the
    heading and height keep them centred, the distance is held from their size; a target unseen
    for lost_after_s makes the vehicle hold. The geofence, battery and fault failsafes apply."""
    settings = FollowSettings(distance_m=body.distance_m)
    flight.track(TrackStart(body.target, body.u_px, body.v_px, body.lost_after_s, settings), by)
    return done(flight)


@api.post("/commands/track/stop", response_model=CommandOut)
def track_stop(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Let the person go and hold where it is."""
    flight.track_stop(by)
    return done(flight)


@api.post("/commands/return", response_model=CommandOut, name="return")
def return_home(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Fly to the recovery point and land."""
    flight.return_home(by)
    return done(flight)


@api.post("/commands/land", response_model=CommandOut)
def land(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Descend where it is and disarm on touchdown."""
    flight.land(by)
    return done(flight)


@api.post("/commands/emergency_stop", response_model=CommandOut)
def emergency_stop(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Motors off and disarmed at once: BEAVIS floats."""
    flight.emergency_stop(by)
    return done(flight)


@api.post("/commands/clear_faults", response_model=CommandOut)
def clear_faults(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """On the ground, after checking the failed motor: forget the fault."""
    flight.clear_faults(by)
    return done(flight)
