"""`beavis-gs serve`: the ground-station service (API + flight process) under uvicorn."""

from __future__ import annotations

import faulthandler
import ipaddress
import os
import signal
import socket
from contextlib import contextmanager
from pathlib import Path

import uvicorn

from groundstation.api import ServeSettings, create_app
from groundstation.session import SessionConfig


def default_data_dir() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "beavis-gs"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(host: str, port: int, session: SessionConfig, data_dir: Path | None, token: str | None) -> int:
    faulthandler.register(signal.SIGUSR1)  # `kill -USR1` prints every thread's stack: a hung shutdown explains itself
    if not is_loopback(host) and not token:
        raise SystemExit(f"beavis-gs: refusing to serve on {host} without --token: anyone on that network could fly the "
                         "vehicle (bind 127.0.0.1, or pass --token)")
    data_dir = data_dir or default_data_dir()
    if session.log_dir is None:
        session.log_dir = str(data_dir / "logs")
    try:
        sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except OSError as exc:
        raise SystemExit(f"beavis-gs: cannot listen on {host}:{port}: {exc.strerror}") from None
    bound = sock.getsockname()[1]
    app = create_app(ServeSettings(session=session, data_dir=data_dir, token=token))
    config = uvicorn.Config(app, log_level="warning", access_log=False, ws="websockets-sansio", lifespan="on",
                            timeout_graceful_shutdown=5)
    server = uvicorn.Server(config)
    shown = f"[{host}]" if ":" in host else host

    original = server.startup

    async def startup(sockets=None) -> None:  # announce once the vehicle is connected and the socket served
        await original(sockets=sockets)
        if server.started:
            waiting = "" if app.state.vehicle_connected else ", not reachable yet: retrying"
            print(f"beavis-gs: serving on http://{shown}:{bound}/ (vehicle {app.state.vehicle_uri}{waiting}, logs in {session.log_dir})",
                  flush=True)

    server.startup = startup

    @contextmanager
    def signals():
        """Ctrl-C or SIGTERM: a clean shutdown (flight process, emulator, the log's footer); a second
        one forces it. (uvicorn's own handling re-raises the signal afterwards, which interrupts
        the shutdown it just did and prints a traceback.)"""

        def stop(*_) -> None:
            if server.should_exit:
                server.force_exit = True
            server.should_exit = True

        old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)

    server.capture_signals = signals
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    return 0 if server.started else 1


def main_args(args) -> int:
    from groundstation.cli import _session_config

    return serve(args.host, args.port, _session_config(args), Path(args.data_dir) if args.data_dir else None, args.token)

