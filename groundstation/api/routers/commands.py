"""The pilot's commands (each needs the lease). A command the session's state does not allow is
answered 409, naming the states it needs."""

from __future__ import annotations

import dataclasses

from groundstation.api.deps import FlightApiDep, Pilot, StationDep
from groundstation.api.models import CommandOut, StartIn, StartOut, TakeoffIn
from groundstation.api.routers import router
from groundstation.api.routers.missions import stored
from groundstation.session.process import FlightApi

api = router("commands")


def done(flight: FlightApi, detail: str = "") -> CommandOut:
    """The answer to a command carried out: the state the session is in now."""
    return CommandOut(ok=True, state=flight.status().state, detail=detail)


@api.post("/commands/arm", response_model=CommandOut)
def arm(flight: FlightApiDep, by: Pilot) -> CommandOut:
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
