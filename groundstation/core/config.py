"""What a station run is configured with: the flight session's settings (`serve` and `fly` alike),
the service's own, and where missions and logs live on disk."""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from urllib.parse import urlsplit

from groundstation.core.flight.params import FlightParams
from groundstation.core.mission.energy import EnergyProfile

try:
    VERSION = version("beavis-gs")  # the installed package's, as pyproject.toml gives it
except PackageNotFoundError:  # (run from a checkout that was never installed)
    VERSION = "unknown"

# Telemetry silence that counts as a lost link: a loss is reported within 0.5 s (the stock
# firmware's radio gives up after 1 s); the vehicle's watchdog stops its motors either way.
LINK_TIMEOUT_S = 0.3
BALLOON_DIAMETER_M = 0.61  # the balloon drawn: Table 1's 126.2 g at take-off needs about 61 cm
# A mission paused by a link loss shorter than this resumes by itself once the vehicle holds again.
RESUME_AFTER_LOSS_S = 2.0
PILOT_LOST_ACTIONS = ("hold", "continue", "return", "land")  # what the air does when the pilot's page goes


@dataclass
class SessionConfig:
    link: str = "sim"  # "sim" starts the emulated firmware; anything else is a cflib URI
    detector: str = "beavis"
    seed: int = 0  # emulated vehicle: noise seed
    sim_battery_pct: float = 100.0  # emulated vehicle: charge at power-on
    sim_thermal: str = "on"  # emulated vehicle: its downward thermal camera (protocols.control_lines.THERMAL_SETTINGS)
    sim_camera: bool = False  # emulated vehicle: it carries the AI-deck's front camera (serve turns it on)
    camera: str | None = None  # a real AI-deck's stream, tcp://HOST:PORT (camera_uri); None: the emulated one's
    world: str | None = None  # what the vehicle flies over (protocols.world.load's spec); None: an empty room
    log_dir: str | None = None  # the flight log (MCAP) goes here; None records nothing
    camera_record_fps: float | None = 5.0  # the front camera's frames the log keeps per second; None: every one
    link_timeout_s: float = LINK_TIMEOUT_S
    resume_after_loss_s: float = RESUME_AFTER_LOSS_S
    pilot_lost: str = "hold"  # one of PILOT_LOST_ACTIONS (PX4's NAV_DLL_ACT, for the pilot's station)
    # Where the emulated vehicle and the flight process say where they are, so that a restarted
    # station finds them (serve: the data directory's run/); None: a private one, found by nobody.
    run_dir: str | None = None
    profile: EnergyProfile = field(default_factory=EnergyProfile)
    params: FlightParams | None = None  # a tuned set for the flight core (--params FILE); None: the defaults
    # Where the vehicle is set down, in the world's frame (metres): its estimate starts there, as a
    # Crazyflie's from kalman.initialX/Y, and the emulated one is put there. A fleet's stand apart.
    home_m: tuple[float, float] = (0.0, 0.0)
    # An emulated fleet sharing one emulated Crazyradio (`serve --shared-radio`): each vehicle's
    # share of its 250 kbps (1/N); None: a radio of its own.
    radio_share: float | None = None
    sim_thermal_every: int = 1  # the emulated vehicle's beavis.thermEvery at power-on (a shared radio's plan)


def camera_uri(text: str) -> tuple[str, int]:
    """The host and port of tcp://HOST:PORT (a real AI-deck answers at tcp://192.168.4.1:5000);
    ValueError names the problem."""
    parts = urlsplit(text)
    if parts.scheme != "tcp" or not parts.hostname or parts.path not in ("", "/"):
        raise ValueError(f"a camera is tcp://HOST:PORT, not {text!r}")
    try:
        port = parts.port
    except ValueError:
        raise ValueError(f"the camera's port in {text!r} is not 0..65535") from None
    if port is None:
        raise ValueError(f"the camera's URI {text!r} has no port (the AI-deck's is 5000)")
    return parts.hostname, port


@dataclass(frozen=True)
class Access:
    """Who may reach the service besides the token's holders: TLS, and the host names and pages
    (origins) the user adds to the station's own (`--allowed-host`, `--allow-origin`)."""

    tls_cert: Path | None = None
    tls_key: Path | None = None
    allowed_hosts: tuple[str, ...] = ()
    allowed_origins: tuple[str, ...] = ()

    @property
    def tls(self) -> bool:
        return self.tls_cert is not None


@dataclass
class ServeSettings:
    session: SessionConfig
    data_dir: Path  # missions live in data_dir/missions
    token: str | None = None  # every call and the WebSocket need `Authorization: Bearer <token>`
    api_url: str | None = None  # where this service answers (the browser UI calls it); None: no UI
    balloon_diameter_m: float = BALLOON_DIAMETER_M  # drawn in the 3D view and the logs' scene
    # The live Foxglove bridge (recorder/foxglove_live.py): off with None, 0 picks a free port. The Foxglove
    # protocol has no authentication (the token does not reach it): loopback unless --token.
    foxglove_port: int | None = None
    foxglove_host: str = "127.0.0.1"
    replay: Path | None = None  # a flight log played back instead of a vehicle flown (records nothing)
    replay_speed: float = 1.0
    shadows: bool = True  # the 3D view's lights cast shadows (half a frame's cost where WebGL is software)
    bind_host: str = "127.0.0.1"  # the address and port served (api/guard.py answers to their names only)
    port: int = 0
    access: Access = field(default_factory=lambda: Access())

    @property
    def log_dir(self) -> Path | None:
        return Path(self.session.log_dir) if self.session.log_dir else None


def default_data_dir() -> Path:
    """$XDG_DATA_HOME/beavis-gs (~/.local/share/beavis-gs)."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "beavis-gs"


def toc_cache_dir() -> Path:
    """$XDG_CACHE_HOME/beavis-gs/toc (~/.cache/beavis-gs/toc): cflib's copies of the vehicles'
    parameter and log tables, by their CRC, so that a vehicle seen before connects without
    downloading them again (as cfclient keeps its own); private, as cflib evaluates what it reads there."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = Path(base) / "beavis-gs" / "toc"
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    return path


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
