"""`beavis-gs sitl` (also `python -m firmware_bridge`): the emulated BEAVIS firmware, serving CRTP
over UDP as cflib expects it, with --serial as CPX frames on a pty, and with --camera-port the
AI-deck's front camera as its Wi-Fi streamer sends it (CPX over TCP). It prints the URIs to
connect to; lines on stdin change the link and the simulated world (protocols/control_lines.py)."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from firmware_bridge.terrain import Box
from protocols import control_lines as ctl
from protocols.scheduling import VEHICLE_NICE, raised
from protocols.world import WORLD_HELP, WorldError, load

if TYPE_CHECKING:  # (imported when it runs: the parser alone must stay light for `beavis-gs --help`)
    from firmware_bridge.aideck import Deck
    from firmware_bridge.control import ControlSocket
    from firmware_bridge.firmware import Firmware
    from firmware_bridge.udp_server import UdpServer

PROG = "beavis-gs sitl"


def _percent(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a percentage, got {text!r}") from None
    if not 0.0 <= value <= 100.0:
        raise argparse.ArgumentTypeError(f"a percentage must be between 0 and 100, got {value}")
    return value


def home_spec(text: str) -> tuple[float, float]:
    """An argparse type: X,Y in metres, finite."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a home is X,Y in metres, not {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"a home is X,Y in finite metres, not {text!r}")
    return x, y


def world_spec(text: str) -> str:
    """An argparse type: a world `load` accepts, kept as given (the vehicle loads it again)."""
    try:
        load(text)
    except WorldError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_arguments(e: argparse.ArgumentParser) -> None:
    e.add_argument("--udp-port", type=int, default=19850, help="0 picks a free port (the URI is printed)")
    e.add_argument(
        "--serial", metavar="PATH", default=None, help="also serve CPX over a pty linked at PATH (e.g. /dev/ttyUSB7)"
    )
    e.add_argument("--loss", type=float, default=0.0, help="packet loss probability, both ways")
    e.add_argument("--latency-ms", type=float, default=0.0, help="added one-way latency")
    e.add_argument("--thermal-every", type=int, default=1, metavar="K",
                   help="beavis.thermEvery at power-on, as a vehicle keeps it (persistent): one thermal frame in K")
    e.add_argument("--radio-share", type=float, default=None, metavar="F",
                   help="one of several vehicles on a shared Crazyradio: this share of its 250 kbps (1/N for N "
                   "vehicles), both ways, the rest lost as on a saturated radio (default: a radio of its own)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--home", type=home_spec, default=(0.0, 0.0), metavar="X,Y",
                   help="where on the floor it is set down, in metres (a fleet's vehicles stand apart)")
    e.add_argument("--battery-pct", type=_percent, default=100.0, help="state of charge at power-on")
    e.add_argument("--thermal", choices=ctl.THERMAL_SETTINGS, default="on",
                   help="the downward MLX90640 thermal camera, or one broken from power-on (the app says so, flies on)")
    e.add_argument("--camera-port", type=int, default=None, metavar="P",
                   help="the AI-deck's front camera streamed on this TCP port (0: a free one; the URI is printed); "
                   "no camera without it")
    e.add_argument("--camera-format", choices=("jpeg", "raw"), default="jpeg",
                   help="jpeg: 324x324 JPEG frames; raw: the stock streamer's 324x244 raw window")
    e.add_argument("--camera-fps", type=float, default=15.0, help="the front camera's frame rate (1..60)")
    e.add_argument("--world", type=world_spec, default=None, metavar="WORLD", help=WORLD_HELP)
    e.add_argument(
        "--stdin-control",
        action="store_true",
        help="take commands on stdin and exit when it closes (a test rig's emulator, gone with its parent)",
    )
    e.add_argument("--control", metavar="PATH", default=None,
                   help="also take commands on a Unix socket at PATH (mode 0600), replies on each connection; "
                   "how the ground station runs its emulator, which outlives a crashed station as a vehicle would")
    e.add_argument("--idle-exit-s", type=float, default=0.0, metavar="S",
                   help="power off after S seconds with no radio traffic and no control connection (0: never)")


def _handlers(firmware: Firmware, server: UdpServer, reply: Callable[[str], None],
              power_off: Callable[[], None], deck: Deck | None) -> dict[type, Callable[[Any], None]]:
    """What each control line does (the table `protocols.control_lines` parses them into); a reply goes
    to `reply` (stdout, or the connection the line came on)."""

    def obstacle(c: ctl.Obstacle) -> None:
        box = Box(c.x_min, c.x_max, c.y_min, c.y_max, c.top_m, 0.0, c.duration_s, c.temp_c)
        firmware.inject_obstacle(box)
        if deck is not None:
            deck.put(box)

    def walker(c: ctl.Walker) -> None:
        if deck is None:
            raise ValueError("no front camera to see a person (sitl --camera-port)")
        deck.put(c)

    return {
        ctl.Loss: lambda c: server.set_loss(c.p),
        ctl.Latency: lambda c: server.set_latency_ms(c.ms),
        ctl.Cut: lambda c: server.cut(c.seconds),
        ctl.Corrupt: lambda c: server.set_corrupt(c.p),
        ctl.Gust: lambda c: firmware.inject_gust(c.vx_mps, c.vy_mps, c.duration_s),
        ctl.Obstacle: obstacle,
        ctl.Walker: walker,
        ctl.TruthRequest: lambda c: reply(firmware.truth().encode()),
        ctl.Quit: lambda c: power_off(),
    }


def _control(lines: Iterable[str], handlers: dict[type, Callable[[Any], None]]) -> None:
    """Carry out control lines until the input ends."""
    for line in lines:
        _carry_out(line, handlers)


def _carry_out(line: str, handlers: dict[type, Callable[[Any], None]]) -> None:
    """One control line; a bad one is reported and skipped."""
    if not line.split():
        return
    try:
        cmd = ctl.parse(line)
        handlers[type(cmd)](cmd)
    except ValueError as exc:  # a line that does not parse (ProtocolError), or a value the link refuses
        print(f"bad command {line.strip()!r}: {exc} (usage: {ctl.USAGE})", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from firmware_bridge.firmware import Firmware
    from firmware_bridge.serial_server import SerialServer
    from firmware_bridge.udp_server import UdpServer

    _check(args)
    raised(VEHICLE_NICE)  # (hardware with a processor of its own: protocols/scheduling.py)
    firmware = Firmware(seed=args.seed, soc=args.battery_pct / 100.0, thermal=args.thermal != "off",
                        world=None if args.world is None else load(args.world), home_m=args.home)
    firmware.break_camera(args.thermal)
    firmware.params.power_on("beavis.thermEvery", args.thermal_every)
    serial_server = None
    deck = _deck(args, firmware)
    try:
        server = UdpServer(firmware, port=args.udp_port, loss=args.loss, latency_ms=args.latency_ms,
                           radio_share=args.radio_share)
        if args.serial:
            serial_server = SerialServer(firmware, args.serial, clock=False).start()
            server.outputs.append(serial_server.emit)  # one vehicle, one clock
    except (ValueError, OSError) as exc:
        if deck is not None:
            deck.stop()
        raise SystemExit(f"beavis-gs: {exc}") from None
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    if args.stdin_control:  # its parent decides when it stops (stdin closes), not a terminal's Ctrl-C
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    server.start()
    for uri in (server.uri, None if serial_server is None else serial_server.uri, None if deck is None else deck.uri):
        if uri is not None:
            print(uri, flush=True)

    def control() -> None:
        _control(sys.stdin, _handlers(firmware, server, lambda text: print(text, flush=True), done.set, deck))
        if args.stdin_control:
            done.set()

    threading.Thread(target=control, daemon=True).start()
    sockets = _control_socket(args, firmware, server, done, deck)
    while not done.wait(1.0):
        if args.idle_exit_s > 0 and _idle_s(server, sockets) > args.idle_exit_s:
            print(f"beavis-gs sitl: nothing heard for {args.idle_exit_s:g} s: powering off", file=sys.stderr,
                  flush=True)
            break
    server.stop()
    for part in (serial_server, sockets, deck):
        if part is not None:
            part.stop()
    return 0


def _check(args: argparse.Namespace) -> None:
    for name, port in (("--udp-port", args.udp_port), ("--camera-port", args.camera_port)):
        if port is not None and not 0 <= port <= 65535:
            raise SystemExit(f"beavis-gs: {name} must be 0..65535, got {port}")
    if not 1.0 <= args.camera_fps <= 60.0:
        raise SystemExit(f"beavis-gs: --camera-fps must be 1..60 (the HM01B0's), got {args.camera_fps:g}")


def _deck(args: argparse.Namespace, firmware: Firmware) -> Deck | None:
    """The AI-deck's camera where --camera-port asks for it, following the vehicle's true pose."""
    if args.camera_port is None:
        return None
    from firmware_bridge.aideck import Deck, DeckConfig

    try:
        deck = Deck(DeckConfig(args.camera_port, args.camera_format, args.camera_fps, args.world, args.seed))
    except OSError as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    firmware.pose_sinks.append(deck.update)
    return deck


def _control_socket(args: argparse.Namespace, firmware: Firmware, server: UdpServer,
                    done: threading.Event, deck: Deck | None) -> ControlSocket | None:
    if args.control is None:
        return None
    from firmware_bridge.control import ControlSocket

    def handle(line: str, reply: Callable[[str], None]) -> None:
        _carry_out(line, _handlers(firmware, server, reply, done.set, deck))

    try:
        return ControlSocket(Path(args.control), handle).start()
    except OSError as exc:
        server.stop()
        if deck is not None:
            deck.stop()
        raise SystemExit(f"beavis-gs: cannot take control lines at {args.control}: {exc}") from None


def _idle_s(server: UdpServer, sockets: ControlSocket | None) -> float:
    """How long nothing has reached the vehicle: no datagram, no control line, no control client."""
    if sockets is not None and sockets.clients > 0:
        return 0.0
    last = max(server.last_rx, sockets.last_seen if sockets is not None else 0.0)
    return time.monotonic() - last


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog=PROG, description="The emulated BEAVIS firmware, serving CRTP over UDP as cflib expects"
    )
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
