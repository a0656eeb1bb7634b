"""The service put together: the REST and WebSocket API under /api/v1 behind its guard, and in its
lifespan the recorder, the live Foxglove bridge, the flight process (or a replay) and the browser
UI, started with it and stopped with it; and how refusals become HTTP answers. Here, not in api/,
because it is the one place that knows every room it joins (the API itself knows no UI).

The session itself runs in the flight process; this process serves HTTP, records the bridged
bus, and fans it out to WebSocket clients at the rate each asks for.
"""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator, Mapping, Sequence
from contextlib import AsyncExitStack, asynccontextmanager
from dataclasses import replace
from typing import Annotated

from fastapi import Depends, FastAPI, Header, Path, Request
from fastapi.responses import JSONResponse
from starlette.requests import HTTPConnection

from groundstation.adapters.recorder import Recorder
from groundstation.adapters.recorder.foxglove_live import BridgeError, LiveBridge
from groundstation.adapters.recorder.metadata import Metadata, mission_metadata, station_metadata
from groundstation.adapters.recorder.replay import Replay
from groundstation.core import log_lines, radio
from groundstation.core.config import VERSION, ServeSettings
from groundstation.core.mapping.live_survey import LiveSurvey
from groundstation.core.mission.model import Mission, MissionError
from groundstation.core.radio import THERM_EVERY, RadioPlan
from groundstation.core.state_table import CommandRefused
from groundstation.core.vehicles import fleet_settings
from groundstation.service.api.deps import auth
from groundstation.service.api.guard import Doors, Guard
from groundstation.service.api.lease import LeaseRefused
from groundstation.service.api.routers import (
    V1,
    commands,
    emulated,
    jobs,
    lease,
    logs,
    missions,
    params,
    replay,
    state,
    stream,
    vehicles,
)
from groundstation.service.api.routers.vehicles import VEHICLE_PATH
from groundstation.service.api.station import Fleet, Station, UnknownVehicle
from groundstation.service.api.traffic import TrafficMonitor
from groundstation.service.session.boundary import FlightApi, FlightProcessError
from groundstation.service.session.process import FlightClient, FlightProcess
from groundstation.service.ui import relay
from protocols.states import EventKind
from protocols.status import VehicleSnapshot


def create_app(settings: ServeSettings, vehicles: int = 1, links: Sequence[str] = (),
               pilot_lost_by: Mapping[str, str] | None = None) -> FastAPI:
    """The service of a station flying `vehicles` emulated vehicles (or the one `settings` names,
    or one real vehicle on each of `links`), each with the pilot-lost action `pilot_lost_by` names
    (the session's where it names none)."""
    fleet = Fleet([Station(each, vehicle) for vehicle, each in
                   fleet_settings(settings, vehicles, links, pilot_lost_by or {})])
    station = fleet.first

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async with AsyncExitStack() as parts:  # each part closed in reverse, however far start-up got
            parts.callback(log_lines.uninstall, log_lines.install(station.bus, "api"))
            for each in fleet:
                parts.callback(each.jobs.close)
                _record(each, parts)
            if settings.replay is None:  # (a replay plays the recorded maps)
                _survey_maps(fleet, parts)
            app.state.foxglove_url = _bridge(fleet, settings, parts)
            status = await _fly_all(fleet, parts)
            app.state.radios = await asyncio.to_thread(_share_radios, fleet)
            if len(fleet) > 1:
                traffic = TrafficMonitor(fleet).start()
                parts.push_async_callback(asyncio.to_thread, traffic.close)
            app.state.vehicle_uri = status.link.uri
            app.state.camera_uri = status.camera_uri
            app.state.vehicle_connected = status.link.connected or status.replay
            if settings.api_url is not None:  # (the UI is the API's client: it needs the API's address)
                app.state.viser_port, app.state.viser_secret = _view(fleet, settings, settings.api_url, status,
                                                                  app.state.radios, parts)
            yield

    app = FastAPI(
        title="beavis-gs",
        version=VERSION,
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        description="Ground station for BEAVIS. Control calls need the pilot lease (header X-Lease-Id); "
        "with a token configured every call needs Authorization: Bearer <token>. A station flying several "
        "vehicles serves each one's routes under /api/v1/vehicles/{vehicle_id}/ (GET /api/v1/vehicles lists "
        "them); the routes without a vehicle are the first's.",
    )
    app.state.fleet = fleet
    app.state.radios = ()  # (the plans of the radios vehicles share, once the fleet is up)
    app.state.station = station
    app.state.viser_port = None
    access = settings.access
    app.add_middleware(Guard, doors=Doors.of(settings.bind_host, settings.port, access.tls, access.allowed_hosts,
                                             access.allowed_origins))
    app.state.foxglove_url = None
    app.include_router(relay.page)
    _routes(app)
    for error in (CommandRefused, LeaseRefused, UnknownVehicle):
        app.add_exception_handler(error, _refused)
    app.add_exception_handler(FlightProcessError, _flight_gone)
    return app


def _view(fleet: Fleet, settings: ServeSettings, api_url: str, status: VehicleSnapshot,
          radios: tuple[RadioPlan, ...], parts: AsyncExitStack) -> tuple[int, str]:
    """The 3D view's server, stopped with the service: its port and secret."""
    from groundstation.service.ui.view import StationView

    view = StationView(fleet.first, api_url, settings.token, status.emulated,
                       settings.balloon_diameter_m, replay=status.replay, tls_cert=settings.access.tls_cert,
                       shadows=settings.shadows, fleet=fleet, radios=radios)
    parts.push_async_callback(asyncio.to_thread, view.stop)
    return view.port, view.secret


def _vehicle(conn: HTTPConnection, vehicle_id: Annotated[str, Path(description="b1, b2, ...: GET /api/v1/vehicles")],
             authorization: Annotated[str | None, Header()] = None) -> None:
    """The vehicle a path names, after the token (a caller without it learns no vehicle's name).
    The stream checks both itself, and answers with its close codes."""
    if conn.scope["type"] == "http":
        auth(conn, authorization)
        conn.app.state.fleet.get(vehicle_id)


def _routes(app: FastAPI) -> None:
    """Every resource under /api/v1, and each vehicle's own again under /api/v1/vehicles/{id}."""
    own = (state.routes, missions.routes, commands.routes, commands.command_routes(), params.routes,
           emulated.routes, logs.routes, jobs.routes, lease.routes, stream.routes)
    for routes in (*own, replay.routes, vehicles.routes):
        app.include_router(routes, prefix=V1)
    for routes in own:
        app.include_router(routes, prefix=V1 + VEHICLE_PATH, dependencies=[Depends(_vehicle)])


def _stored(station: Station, mission_id: str) -> Mission | None:
    try:
        return station.store.get(mission_id)
    except (KeyError, MissionError):
        return None


def _survey_maps(fleet: Fleet, parts: AsyncExitStack) -> None:
    """The live survey maps: each vehicle's own, and a fleet's fleet surveys' merged ones."""
    surveys = [LiveSurvey(each.bus, lambda mid, each=each: _own(each, mid)) for each in fleet]  # type: ignore[misc]
    if len(fleet) > 1:
        surveys.append(LiveSurvey({each.vehicle.id: each.bus for each in fleet}, lambda mid: _stored(fleet.first, mid)))
    for survey in surveys:
        parts.push_async_callback(asyncio.to_thread, survey.close)


def _share_radios(fleet: Fleet) -> tuple[RadioPlan, ...]:
    """Each radio several vehicles share (the emulated one of --shared-radio, or the real ones
    their links name), its vehicles' thermal cameras lowered to the rate its budget allows
    (core/radio.py), said on each one's events and on stderr."""
    if fleet.first.settings.session.radio_share:
        groups = [tuple(each.vehicle.id for each in fleet)]
    else:
        groups = radio.shared({each.vehicle.id: each.settings.session.link for each in fleet
                               if each.settings.session.link != "sim"})  # (each emulated one on a radio of its own)
    return tuple(_share_radio(fleet, ids) for ids in groups)


def _share_radio(fleet: Fleet, ids: tuple[str, ...]) -> RadioPlan:
    plan = radio.plan(ids)
    for vehicle in ids:
        each = fleet.get(vehicle)
        try:
            if each.flight is not None:
                each.flight.set_param(THERM_EVERY, plan.thermal_every)
        except (CommandRefused, FlightProcessError) as exc:
            each.note(f"the thermal camera's rate could not be lowered: {getattr(exc, 'reason', exc)}", "station",
                      EventKind.LINK)
        each.note(plan.says(), "station", EventKind.LINK)
    print(f"beavis-gs: {plan.says()}", file=sys.stderr, flush=True)
    return plan


def _own(station: Station, mission_id: str) -> Mission | None:
    """A mission whose map the vehicle's own live survey builds: any but a fleet survey's part
    (whose frames build the fleet's one map)."""
    mission = _stored(station, mission_id)
    return None if mission is None or mission.part_of is not None else mission


def _record(station: Station, parts: AsyncExitStack) -> None:
    """The recorder, on the bridged bus (here, not in the flight process: its encoding and
    compression would compete with the 100 Hz loop for that process's GIL). A replay records nothing."""
    settings = station.settings
    if settings.log_dir is None or settings.replay is not None:
        return
    recorder = Recorder(
        station.bus, settings.log_dir, metadata=lambda: _metadata(station),
        mission=lambda mid: mission_metadata(mid, station.store.get(mid).model_dump_json()),
        balloon_diameter_m=settings.balloon_diameter_m, camera_fps=settings.session.camera_record_fps,
    )
    parts.push_async_callback(asyncio.to_thread, recorder.close)


def _bridge(fleet: Fleet, settings: ServeSettings, parts: AsyncExitStack) -> str | None:
    """The live Foxglove bridge, beside the recorders on the same buses (a fleet's each under its
    vehicle's id); its URL."""
    if settings.foxglove_port is None:
        return None
    buses = fleet.first.bus if len(fleet) == 1 else {each.vehicle.id: each.bus for each in fleet}

    def mission_json(vehicle: str, mission_id: str) -> str:
        return (fleet.get(vehicle) if vehicle else fleet.first).store.get(mission_id).model_dump_json()

    try:
        bridge = LiveBridge(buses, settings.foxglove_host, settings.foxglove_port, settings.balloon_diameter_m,
                            mission_json=mission_json)
    except BridgeError as exc:
        print(f"beavis-gs: {exc}", file=sys.stderr, flush=True)
        raise
    parts.push_async_callback(asyncio.to_thread, bridge.close)
    return bridge.url


async def _fly_all(fleet: Fleet, parts: AsyncExitStack) -> VehicleSnapshot:
    """Every vehicle's flight process started side by side (each waits seconds for its vehicle);
    the first's status at start. The first failure is raised once all have answered, so that
    every process started is in `parts` to be stopped."""
    started = await asyncio.gather(*(_fly(each, each.settings, parts) for each in fleet), return_exceptions=True)
    for each, result in zip(fleet, started, strict=True):
        if isinstance(result, BaseException):
            raise result
        each.flight = result[0]
    first = started[0]
    assert not isinstance(first, BaseException)
    return first[1]


async def _fly(station: Station, settings: ServeSettings, parts: AsyncExitStack) -> tuple[FlightApi, VehicleSnapshot]:
    """The flight process, or a replay in its place; and how it stands at start."""
    if settings.replay is not None:
        replay = await asyncio.to_thread(Replay, settings.replay, station.receive, settings.replay_speed)
        parts.push_async_callback(asyncio.to_thread, replay.close)
        station.replay = replay
        return replay, replay.status()
    try:
        fp = await asyncio.to_thread(FlightProcess, replace(settings.session, log_dir=None), station.receive,
                                     on_event=lambda why: station.note(why, "station", EventKind.STATION))
    except (CommandRefused, FlightProcessError) as exc:
        print(f"beavis-gs: the vehicle {station.vehicle.id} is not reachable: {getattr(exc, 'reason', exc)}",
              file=sys.stderr, flush=True)
        raise
    parts.push_async_callback(asyncio.to_thread, fp.close)
    return FlightClient(fp), fp.initial_status


async def _refused(_request: Request, exc: Exception) -> JSONResponse:
    """A command the session or the lease refused: its reason, with the status it names."""
    assert isinstance(exc, CommandRefused | LeaseRefused | UnknownVehicle)
    return JSONResponse({"detail": exc.reason}, status_code=exc.status)


async def _flight_gone(_request: Request, exc: Exception) -> JSONResponse:
    return JSONResponse({"detail": str(exc)}, status_code=503)


def _metadata(station: Station) -> Metadata:
    flight, vehicle = station.flight, station.vehicle
    meta = station_metadata() if flight is None else station_metadata(flight.status(), flight.params())
    return meta | {"vehicle": {"id": vehicle.id, "colour": vehicle.colour, "home_m": repr(vehicle.home_m)}}
