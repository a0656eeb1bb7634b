"""`beavis-gs serve`: the ground-station service (API + flight process) under uvicorn."""

from __future__ import annotations

import faulthandler
import signal
import socket
import ssl
import sys
import webbrowser
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import uvicorn
from fastapi import FastAPI

from groundstation.adapters.recorder.check import LogError, verify
from groundstation.core import radio
from groundstation.core.config import (
    BALLOON_DIAMETER_M,
    Access,
    ServeSettings,
    SessionConfig,
    default_data_dir,
    is_loopback,
)
from groundstation.core.vehicles import VEHICLES_MAX, homes, vehicle_of
from groundstation.programs.apps.logs import unfinished_notice
from groundstation.programs.apps.service import create_app
from protocols.world import load

PING_S = 3.0  # each WebSocket (a browser's page, a stream client) is pinged this often
PONG_S = 5.0  # and dropped when it has not answered for this long


def clear_text_warning(host: str, access: Access) -> str | None:
    """What `serve` warns of when it listens beyond this machine without TLS."""
    if is_loopback(host) or access.tls:
        return None
    return (f"beavis-gs: warning: serving on {host} without TLS: the token and the flight travel in clear over the "
            "network (give --tls-cert and --tls-key)")


def _check_tls(access: Access) -> None:
    """Both halves of TLS or neither, each a file that loads: a clear refusal before anything starts."""
    if (access.tls_cert is None) != (access.tls_key is None):
        raise SystemExit("beavis-gs: --tls-cert and --tls-key go together")
    if access.tls_cert is None or access.tls_key is None:
        return
    try:
        ssl.create_default_context(ssl.Purpose.CLIENT_AUTH).load_cert_chain(access.tls_cert, access.tls_key)
    except (OSError, ssl.SSLError) as exc:
        raise SystemExit(f"beavis-gs: cannot use the TLS certificate {access.tls_cert} with the key "
                         f"{access.tls_key}: {exc}") from None


def _check_fleet(vehicles: int, session: SessionConfig, shared_radio: bool = False,
                 links: Sequence[str] = ()) -> list[radio.RadioPlan]:
    """A fleet the station can fly, refused by name before anything starts; the plan of each
    radio its vehicles share (the emulated one of `shared_radio`, the real ones their URIs name)."""
    n = max(vehicles, len(links))
    if n > 1 and 1 <= n <= VEHICLES_MAX and session.world is not None:
        try:
            homes(session.home_m, n, load(session.world))
        except ValueError as exc:
            raise SystemExit(f"beavis-gs: {n} vehicles: {exc}") from None
    if len(links) > 1:
        return _check_links(vehicles, links, shared_radio)
    plans = []
    if shared_radio and vehicles < 2:
        raise SystemExit("beavis-gs: --shared-radio shares one radio between --vehicles 2 or more")
    if shared_radio:
        try:
            plans.append(radio.plan([vehicle_of(k).id for k in range(1, vehicles + 1)]))
        except radio.RadioError as exc:
            raise SystemExit(f"beavis-gs: --shared-radio: {exc}") from None
    if not 1 <= vehicles <= VEHICLES_MAX:
        raise SystemExit(f"beavis-gs: --vehicles must be 1..{VEHICLES_MAX}, not {vehicles}")
    if vehicles > 1 and session.link != "sim":
        raise SystemExit(f"beavis-gs: --vehicles flies emulated vehicles (--link sim), and {session.link} is a real "
                         "one: give --link once for each real vehicle instead")
    return plans


def _check_links(vehicles: int, links: Sequence[str], shared_radio: bool) -> list[radio.RadioPlan]:
    """Real vehicles, one per --link: each its own Crazyflie, and those on one radio fitting it."""
    if "sim" in links:
        raise SystemExit("beavis-gs: --link sim with other links: emulated vehicles are flown with --vehicles N, "
                         "real ones with one --link each")
    if vehicles not in (1, len(links)):
        raise SystemExit(f"beavis-gs: --vehicles {vehicles} with {len(links)} links: each --link is one vehicle")
    if len(links) > VEHICLES_MAX:
        raise SystemExit(f"beavis-gs: a station flies 1..{VEHICLES_MAX} vehicles, not {len(links)} links")
    if shared_radio:
        raise SystemExit("beavis-gs: --shared-radio emulates one radio for --vehicles N; real vehicles share a "
                         "Crazyradio when their URIs name the same one")
    try:
        return [radio.plan(ids) for ids in radio.shared({vehicle_of(k).id: uri for k, uri in enumerate(links, 1)})]
    except radio.RadioError as exc:
        raise SystemExit(f"beavis-gs: --link: {exc}") from None


def _listen(host: str, port: int) -> socket.socket:
    """The listening socket, bound before uvicorn starts, so that port 0's choice can be printed."""
    try:
        sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except OSError as exc:
        raise SystemExit(f"beavis-gs: cannot listen on {host}:{port}: {exc.strerror}") from None
    return sock


def _announce(server: uvicorn.Server, app: FastAPI, url: str, log_dir: str | None, open_browser: bool) -> None:
    """Print the URL once the vehicle answered and the socket is served (scripts wait for that line);
    with `open_browser`, open the user's browser there, so it starts like a desktop app."""
    original = server.startup

    async def startup(sockets: list[socket.socket] | None = None) -> None:
        await original(sockets=sockets)
        if server.started:
            if app.state.foxglove_url is not None:  # (before the serving line, which scripts wait for)
                print(f"beavis-gs: foxglove on {app.state.foxglove_url} (read-only, no authentication)", flush=True)
            replay = app.state.station.replay
            waiting = "" if app.state.vehicle_connected else ", not reachable yet: retrying"
            if replay is not None:
                print(f"beavis-gs: serving on {url} (REPLAY of {replay.path.name}, {replay.duration_s:.1f} s; "
                      "no vehicle, no commands)", flush=True)
            else:
                camera = f", front camera {app.state.camera_uri}" if app.state.camera_uri else ""
                print(f"beavis-gs: serving on {url} (vehicle {app.state.vehicle_uri}{waiting}{camera}, "
                      f"logs in {log_dir})", flush=True)
                _announce_fleet(app)
            if open_browser:
                webbrowser.open(url)

    server.startup = startup  # type: ignore[method-assign]


def _announce_fleet(app: FastAPI) -> None:
    """A line per vehicle of a fleet, after the serving line (the one that scripts wait for)."""
    fleet = app.state.fleet
    if len(fleet) == 1:
        return
    for station in fleet:
        flight, v = station.flight, station.vehicle
        uri = flight.status().link.uri if flight is not None else "?"
        print(f"beavis-gs: vehicle {v.id} set down at {v.home_m} m on {uri}, logs in {station.settings.log_dir}",
              flush=True)


def _clean_signals(server: uvicorn.Server) -> None:
    """Ctrl-C or SIGTERM: a clean shutdown (flight process, emulator, the log's footer); a second
    one forces it. (uvicorn's own handling re-raises the signal afterwards, which interrupts the
    shutdown it just did and prints a traceback.)"""

    @contextmanager
    def signals() -> Iterator[None]:
        def stop(*_: Any) -> None:
            if server.should_exit:
                server.force_exit = True
            server.should_exit = True

        old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)

    server.capture_signals = signals  # type: ignore[method-assign]


def _check_doors(host: str, token: str | None, access: Access, foxglove_host: str | None) -> None:
    """Refuse to open a door a stranger could walk through: a non-loopback address (the service's,
    or the Foxglove bridge's when it is asked for) without a token, or TLS half-configured."""
    _check_tls(access)
    if foxglove_host is not None and not is_loopback(foxglove_host) and not token:
        raise SystemExit(
            f"beavis-gs: refusing to serve Foxglove on {foxglove_host} without --token: the Foxglove protocol has no "
            "authentication, so anyone on that network could watch the flight (keep --foxglove-host 127.0.0.1, or "
            "pass --token to show this is a deliberate, token-protected deployment)"
        )
    if not is_loopback(host) and not token:
        raise SystemExit(
            f"beavis-gs: refusing to serve on {host} without --token: anyone on that network could fly the "
            "vehicle (bind 127.0.0.1, or pass --token)"
        )


def serve(host: str, port: int, session: SessionConfig, data_dir: Path | None, token: str | None,
          open_browser: bool = False, balloon_diameter_m: float = BALLOON_DIAMETER_M, foxglove_port: int | None = None,
          foxglove_host: str = "127.0.0.1", replay: Path | None = None, replay_speed: float = 1.0,
          access: Access | None = None, shadows: bool = True, vehicles: int = 1, shared_radio: bool = False,
          links: Sequence[str] | None = None, pilot_lost_by: dict[str, str] | None = None) -> int:
    """The service; with `replay`, the same service showing that flight log instead of flying;
    with `vehicles` > 1, that many emulated vehicles flown side by side (on one emulated radio
    with `shared_radio`); with several `links`, one real vehicle on each; `pilot_lost_by`: the
    pilot-lost actions of vehicles that do not take the session's."""
    faulthandler.register(signal.SIGUSR1)  # `kill -USR1` prints every thread's stack: a hung shutdown explains itself
    access = access or Access()
    _check_doors(host, token, access, foxglove_host if foxglove_port is not None else None)
    links = list(links or ())
    plans = _check_fleet(vehicles, session, shared_radio, links)
    n = max(vehicles, len(links))
    unknown = sorted(set(pilot_lost_by or {}) - {vehicle_of(k).id for k in range(1, n + 1)})
    if unknown:
        raise SystemExit(f"beavis-gs: --pilot-lost {unknown[0]}=...: the station flies b1..b{n}, not {unknown[0]}")
    if shared_radio:  # (the emulated vehicles power on as ones flown on this radio before kept their camera's rate)
        session.radio_share = 1.0 / vehicles
        session.sim_thermal_every = plans[0].thermal_every
    warning = clear_text_warning(host, access)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    data_dir = data_dir or default_data_dir()
    if session.log_dir is None:
        session.log_dir = str(data_dir / "logs")
    session.run_dir = str(data_dir / "run")  # (a restarted station finds its vehicle and flight process here)
    notice = unfinished_notice(Path(session.log_dir)) if replay is None else None
    if notice:
        print(notice, file=sys.stderr, flush=True)
    sock = _listen(host, port)
    shown, bound = f"[{host}]" if ":" in host else host, sock.getsockname()[1]
    scheme = "https" if access.tls else "http"
    url = f"{scheme}://{shown}:{bound}/"
    # The UI calls the API as any client would: over loopback when the service listens on every address.
    local = url if host not in ("0.0.0.0", "::") else f"{scheme}://127.0.0.1:{bound}/"
    app = create_app(ServeSettings(session=session, data_dir=data_dir, token=token, api_url=local.rstrip("/"),
                                     balloon_diameter_m=balloon_diameter_m, foxglove_port=foxglove_port,
                                     foxglove_host=foxglove_host, replay=replay, replay_speed=replay_speed,
                                     bind_host=host, port=bound, access=access, shadows=shadows),
                     n, links if len(links) > 1 else (), pilot_lost_by or {})
    # A page that stops answering is dropped within PING_S + PONG_S (its lease goes with it: ui/view.py).
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", access_log=False, ws="websockets-sansio",
                                           lifespan="on", timeout_graceful_shutdown=5, ws_ping_interval=PING_S,
                                           ws_ping_timeout=PONG_S,
                                           ssl_certfile=access.tls_cert, ssl_keyfile=access.tls_key))
    _announce(server, app, url, session.log_dir, open_browser)
    _clean_signals(server)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    return 0 if server.started else 1


def serve_replay(path: Path, host: str, port: int, data_dir: Path | None, token: str | None,
                 open_browser: bool = False, balloon_diameter_m: float = BALLOON_DIAMETER_M, speed: float = 1.0,
                 access: Access | None = None, shadows: bool = True) -> int:
    """`beavis-gs replay`: the service showing the flight log at `path`, which is checked whole first
    (a bad file is named, not a failed start-up)."""
    try:
        verify(path)
    except LogError as exc:
        raise SystemExit(f"beavis-gs: replay: {exc}") from None
    return serve(host, port, SessionConfig(log_dir=None), data_dir, token, open_browser, balloon_diameter_m,
                 replay=path, replay_speed=speed, access=access, shadows=shadows)
