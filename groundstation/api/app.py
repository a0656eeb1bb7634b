"""The FastAPI application: the REST and WebSocket API under /api/v1, its lifespan (the recorder
and the flight process start with it and stop with it), and how refusals become HTTP answers.

The session itself runs in the flight process; this process serves HTTP, records the bridged
bus, and fans it out to WebSocket clients at the rate each asks for.
"""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import replace

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from groundstation.api.lease import LeaseRefused
from groundstation.api.routers import commands, emulator, lease, logs, missions, params, state, stream
from groundstation.api.station import Station
from groundstation.config import VERSION, ServeSettings
from groundstation.recorder import Recorder
from groundstation.recorder.live import BridgeError, LiveBridge
from groundstation.recorder.metadata import mission_metadata, station_metadata
from groundstation.session.process import FlightClient, FlightProcess, FlightProcessError
from groundstation.session.states import CommandRefused
from groundstation.ui import relay


def create_app(settings: ServeSettings) -> FastAPI:
    station = Station(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # The recorder runs here, on the bridged bus, not in the flight process: its encoding and
        # compression would otherwise compete with the 100 Hz loop for that process's GIL.
        recorder = Recorder(
            station.bus, settings.log_dir, metadata=lambda: station_metadata(station.flight),
            mission=lambda mid: mission_metadata(mid, station.store.get(mid).model_dump_json()),
            balloon_diameter_m=settings.balloon_diameter_m,
        ) if settings.log_dir is not None else None
        try:  # the live Foxglove bridge, beside the recorder on the same bus (and, like it, off the loop's process)
            bridge = LiveBridge(
                station.bus, settings.foxglove_host, settings.foxglove_port, settings.balloon_diameter_m,
                mission_json=lambda mid: station.store.get(mid).model_dump_json(),
            ) if settings.foxglove_port is not None else None
        except BridgeError as exc:
            print(f"beavis-gs: {exc}", file=sys.stderr, flush=True)
            if recorder is not None:
                recorder.close()
            raise
        app.state.foxglove_url = bridge.url if bridge is not None else None
        try:
            fp = await asyncio.to_thread(FlightProcess, replace(settings.session, log_dir=None), station.receive)
        except (CommandRefused, FlightProcessError) as exc:
            print(
                f"beavis-gs: the vehicle is not reachable: {getattr(exc, 'reason', exc)}", file=sys.stderr, flush=True
            )
            if bridge is not None:
                bridge.close()
            if recorder is not None:
                recorder.close()
            raise
        station.flight = FlightClient(fp)
        app.state.vehicle_uri = fp.initial_status.link.uri
        app.state.vehicle_connected = fp.initial_status.link.connected
        view = None
        if settings.api_url is not None:  # (the UI is the API's client: it needs the API's address)
            from groundstation.ui.view import StationView

            view = StationView(station, settings.api_url, settings.token, fp.initial_status.emulated,
                               settings.balloon_diameter_m)
            app.state.viser_port = view.port
        try:
            yield
        finally:
            if view is not None:
                await asyncio.to_thread(view.stop)
            await asyncio.to_thread(fp.close)
            if bridge is not None:
                await asyncio.to_thread(bridge.close)
            if recorder is not None:
                await asyncio.to_thread(recorder.close)

    app = FastAPI(
        title="beavis-gs",
        version=VERSION,
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        description="Ground station for BEAVIS. Control calls need the pilot lease (header X-Lease-Id); "
        "with a token configured every call needs Authorization: Bearer <token>.",
    )
    app.state.station = station
    app.state.viser_port = None
    app.state.foxglove_url = None
    app.include_router(relay.page)
    for module in (state, missions, commands, params, emulator, logs, lease, stream):
        app.include_router(module.api)
    app.add_exception_handler(CommandRefused, _refused)
    app.add_exception_handler(LeaseRefused, _refused)
    app.add_exception_handler(FlightProcessError, _flight_gone)
    return app


async def _refused(_request: Request, exc: Exception) -> JSONResponse:
    """A command the session or the lease refused: its reason, with the status it names."""
    assert isinstance(exc, CommandRefused | LeaseRefused)
    return JSONResponse({"detail": exc.reason}, status_code=exc.status)


async def _flight_gone(_request: Request, exc: Exception) -> JSONResponse:
    return JSONResponse({"detail": str(exc)}, status_code=503)
