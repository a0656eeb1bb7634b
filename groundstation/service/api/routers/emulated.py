"""The emulated vehicle's world (the lease; refused on a real link): a motor fault sent over the
radio, gusts, obstacles, people for the front camera, link cuts, and where the simulated vehicle
really is."""

from __future__ import annotations

from fastapi import HTTPException

from groundstation.service.api.deps import FlightApiDep, Pilot
from groundstation.service.api.models import CommandOut, GustIn, LinkCutIn, MotorFaultIn, ObstacleIn, PersonIn, TruthOut
from groundstation.service.api.routers import router
from groundstation.service.api.routers.commands import done
from protocols import control_lines as lines

routes = router("emulator")


@routes.post("/inject/motor", response_model=CommandOut)
def inject_motor(body: MotorFaultIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Emulated vehicle only: motor keeps `health` of its thrust (0 stops it), sent over the radio."""
    flight.inject(lines.MotorFault(body.motor, body.health))
    return done(flight, "injected motor")


@routes.post("/inject/clear", response_model=CommandOut)
def inject_clear(flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Emulated vehicle only: every motor back to full health."""
    flight.inject(lines.MotorFault(0, 1.0))
    return done(flight)


@routes.post("/inject/gust", response_model=CommandOut)
def inject_gust(body: GustIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    flight.inject(lines.Gust(body.vx_mps, body.vy_mps, body.duration_s))
    return done(flight, "injected gust")


@routes.post("/inject/obstacle", response_model=CommandOut)
def inject_obstacle(body: ObstacleIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Emulated vehicle only: a box on the floor (a table, a roof; top_m 0: a patch on the floor) from now for
    duration_s, at temp_c for the thermal camera."""
    if body.x_min >= body.x_max or body.y_min >= body.y_max:
        raise HTTPException(422, "obstacle x_min/y_min must be below x_max/y_max")
    flight.inject(lines.Obstacle(body.x_min, body.x_max, body.y_min, body.y_max, body.top_m, body.duration_s,
                               body.temp_c))
    return done(flight, "injected obstacle")


@routes.post("/inject/person", response_model=CommandOut)
def inject_person(body: PersonIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Emulated vehicle with its front camera only: a person added or moved, walking or standing."""
    flight.inject(lines.Walker(body.person_id, body.x, body.y, body.heading_deg, body.speed_mps, body.length_m))
    return done(flight, "injected person")


@routes.post("/inject/link_cut", response_model=CommandOut)
def inject_link_cut(body: LinkCutIn, flight: FlightApiDep, by: Pilot) -> CommandOut:
    """Emulated vehicle only: the radio goes silent both ways for duration_s."""
    flight.inject(lines.Cut(body.duration_s))
    return done(flight, "injected link_cut")


@routes.get("/sim/truth", response_model=TruthOut)
def sim_truth(flight: FlightApiDep) -> lines.SimTruth:
    """Emulated vehicle only: where the simulated vehicle really is (the station flies on its estimate)."""
    return flight.truth()
