"""The `beavis-gs` command line: campaigns, benchmarks and the terminal demo flight.

JSON goes to stdout, progress to stderr, so `beavis-gs campaign faults --json | jq` works.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence

from tqdm import tqdm

CAMPAIGNS = ("speed", "altitude-step", "faults", "recovery-bound", "lifetime", "balloon", "energy")
DEFAULT_N = {"speed": 20, "altitude-step": 200, "faults": 50, "recovery-bound": 50, "lifetime": 1, "balloon": 1, "energy": 3}
DEFAULT_WIND = {"speed": 0.0, "altitude-step": 0.5, "faults": 1.0, "recovery-bound": 2.0, "lifetime": 0.0, "balloon": 0.0, "energy": 0.0}


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _bounded(what: str, lo: float, hi: float, unit: str = "") -> Callable[[str], float]:
    """An argparse type: a number within lo..hi, with an error naming what it is."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"{what} must be between {lo:g} and {hi:g}{unit}, got {value}")
        return value

    return parse


_wind = _bounded("a wind speed in m/s", 0.0, 10.0, " m/s")
_percent = _bounded("a percentage", 0.0, 100.0)
_link_timeout = _bounded("a link timeout in seconds", 0.05, 10.0, " s")


def _session_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link", default="sim", help='"sim" (the default) starts the emulated vehicle; else a cflib URI, '
                   "e.g. radio://0/80/250K/E7E7E7E7E7")
    p.add_argument("--log-dir", default=None, metavar="DIR", help="write the flight log (MCAP) here")
    p.add_argument("--detector", default="beavis", choices=("beavis", "paper"), help="rotor-fault detector")
    p.add_argument("--sim-battery-pct", type=_percent, default=100.0, help="emulated vehicle: charge at power-on")
    p.add_argument("--sim-seed", type=int, default=0, help="emulated vehicle: noise seed")
    p.add_argument("--link-timeout-s", type=_link_timeout, metavar="S",
                   help="telemetry silence that counts as a lost link (default 0.3 s; the vehicle's watchdog "
                   "stops its motors after beavis.watchdogMs either way)")


def _session_config(args: argparse.Namespace):
    from groundstation.session import SessionConfig

    given = {} if args.link_timeout_s is None else {"link_timeout_s": args.link_timeout_s}  # else the link's default
    return SessionConfig(link=args.link, detector=args.detector, seed=args.sim_seed, sim_battery_pct=args.sim_battery_pct,
                         log_dir=args.log_dir, **given)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="beavis-gs", description="Ground station for BEAVIS, the balloon-enabled aerial vehicle.")
    sub = ap.add_subparsers(dest="command", required=True)

    c = sub.add_parser("campaign", help="lockstep batch simulation reproducing one of the paper's evaluations")
    c.add_argument("name", choices=CAMPAIGNS)
    c.add_argument("--n", type=_positive_int, default=None, help="trials (default keeps each campaign under ~10 s)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--wind", type=_wind, default=None, metavar="MPS", help="wind, gusts included, never above this (m/s)")
    c.add_argument("--diameter-cm", type=float, default=None, help="balloon: the ballast this balloon needs")
    c.add_argument("--json", action="store_true", help="print the result as one JSON object (the default output)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")

    b = sub.add_parser("bench", help="throughput benchmarks, each against its baseline in the same run")
    b.add_argument("what", choices=("sim", "link", "loop"))
    b.add_argument("--seconds", type=float, default=None,
                   help="measuring time per configuration (sim 3, link 10, loop 60 with a third of it as the baseline)")
    b.add_argument("--json", action="store_true")

    e = sub.add_parser("sitl", help="the emulated BEAVIS firmware, serving CRTP over UDP as cflib expects")
    e.add_argument("--udp-port", type=int, default=19850, help="0 picks a free port (the URI is printed)")
    e.add_argument("--serial", metavar="PATH", default=None, help="also serve CPX over a pty linked at PATH (e.g. /dev/ttyUSB7)")
    e.add_argument("--loss", type=float, default=0.0, help="packet loss probability, both ways")
    e.add_argument("--latency-ms", type=float, default=0.0, help="added one-way latency")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--battery-pct", type=_percent, default=100.0, help="state of charge at power-on")
    e.add_argument("--stdin-control", action="store_true",
                   help="take commands on stdin and exit when it closes (how the ground station runs its emulator)")

    v = sub.add_parser("serve", help="the ground-station service: API, WebSocket stream and the live flight session")
    _session_args(v)
    v.add_argument("--host", default="127.0.0.1", help="address to bind (anything but loopback needs --token)")
    v.add_argument("--port", type=int, default=8000, help="0 picks a free port (the URL is printed)")
    v.add_argument("--token", default=None, help="require Authorization: Bearer TOKEN on every call and WebSocket")
    v.add_argument("--data-dir", default=None, metavar="DIR", help="missions (and default logs) live here "
                   "(default $XDG_DATA_HOME/beavis-gs)")

    f = sub.add_parser("fly", help="fly one mission headless through the live session and print a JSON summary")
    f.add_argument("mission", metavar="MISSION.json")
    _session_args(f)
    f.add_argument("--override-energy", action="store_true", help="fly even if the pre-flight check says the battery is short")
    f.add_argument("--json", action="store_true", help="print the summary as one JSON object (the default output)")

    d = sub.add_parser("demo", help="fly a simulated waypoint mission in the terminal")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--wind", type=_wind, default=0.5, metavar="MPS")
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    return ap


def _progress(label: str, quiet: bool) -> tuple[Callable[[float], None] | None, Callable[[], None]]:
    if quiet:
        return None, lambda: None
    bar = tqdm(total=1000, desc=label, file=sys.stderr, leave=False, bar_format="{desc} {bar} {percentage:3.0f}% {elapsed}")

    def update(fraction: float) -> None:
        bar.n = int(1000 * min(max(fraction, 0.0), 1.0))
        bar.refresh()

    return update, bar.close


def _campaign(args: argparse.Namespace) -> dict:
    from groundstation.sim import campaigns

    name = args.name
    if args.diameter_cm is not None and name != "balloon":
        raise SystemExit(f"beavis-gs: --diameter-cm applies to the balloon campaign only, not {name!r}")
    n = args.n or DEFAULT_N[name]
    wind = DEFAULT_WIND[name] if args.wind is None else args.wind
    progress, close = _progress(f"campaign {name}", args.quiet)
    t0 = time.perf_counter()
    try:
        if name == "balloon":
            result = campaigns.balloon(diameter_cm=args.diameter_cm)
        else:
            from groundstation.sim.energy_campaign import energy

            fn = {"speed": campaigns.speed, "altitude-step": campaigns.altitude_step, "faults": campaigns.faults, "recovery-bound": campaigns.recovery_bound, "lifetime": campaigns.lifetime,
                  "energy": energy}[name]
            result = fn(n=n, seed=args.seed, wind_mps=wind, progress=progress)
    except ValueError as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    finally:
        close()
    result["campaign"] = name
    result["wall_s"] = round(time.perf_counter() - t0, 2)
    return result


def _demo(args: argparse.Namespace) -> dict:
    from groundstation.sim.demo import fly_demo

    progress, close = _progress("flying", False)
    try:
        return fly_demo(seed=args.seed, wind_mps=args.wind, progress=progress)
    finally:
        close()


def _sitl(args: argparse.Namespace) -> int:
    import signal
    import threading

    from firmware_bridge.firmware import Firmware
    from firmware_bridge.udp_server import UdpServer

    if not 0 <= args.udp_port <= 65535:
        raise SystemExit(f"beavis-gs: --udp-port must be 0..65535, got {args.udp_port}")
    firmware = Firmware(seed=args.seed, soc=args.battery_pct / 100.0)
    serial_server = None
    try:
        server = UdpServer(firmware, port=args.udp_port, loss=args.loss, latency_ms=args.latency_ms)
        if args.serial:
            from firmware_bridge.serial_server import SerialServer

            serial_server = SerialServer(firmware, args.serial, clock=False).start()
            server.outputs.append(serial_server.emit)  # one vehicle, one clock
    except (ValueError, OSError) as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    if args.stdin_control:  # its parent decides when it stops (stdin closes), not a terminal's Ctrl-C
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    server.start()
    print(server.uri, flush=True)
    if serial_server is not None:
        print(serial_server.uri, flush=True)

    usage = ("loss P | latency MS | cut SECONDS | corrupt P | gust VX VY SECONDS | "
             "obstacle XMIN XMAX YMIN YMAX TOP SECONDS | truth")

    def commands() -> None:  # run-time impairments and the emulated world (usage above)
        for line in sys.stdin:
            words = line.split()
            try:
                if words[:1] == ["gust"]:
                    firmware.inject_gust(*(float(w) for w in words[1:4]))
                elif words[:1] == ["obstacle"]:
                    firmware.inject_obstacle(*(float(w) for w in words[1:7]))
                elif words[:1] == ["truth"]:
                    pos, pwm, armed = firmware.truth()
                    print("truth " + " ".join(f"{v:.4f}" for v in pos) + " " + " ".join(str(v) for v in pwm) + f" {int(armed)}", flush=True)
                elif words[:1] == ["loss"]:
                    server.set_loss(float(words[1]))
                elif words[:1] == ["latency"]:
                    server.set_latency_ms(float(words[1]))
                elif words[:1] == ["cut"]:
                    server.cut(float(words[1]))
                elif words[:1] == ["corrupt"]:
                    server.set_corrupt(float(words[1]))
                elif words:
                    print(f"unknown command {words[0]!r}: {usage}", file=sys.stderr, flush=True)
            except (IndexError, ValueError, TypeError) as exc:
                print(f"bad command {line.strip()!r}: {exc} (usage: {usage})", file=sys.stderr, flush=True)
        if args.stdin_control:
            done.set()

    threading.Thread(target=commands, daemon=True).start()
    done.wait()
    server.stop()
    if serial_server is not None:
        serial_server.stop()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "sitl":
        return _sitl(args)
    if args.command == "serve":
        from groundstation.serve import main_args

        return main_args(args)
    if args.command == "campaign":
        out = _campaign(args)
    elif args.command == "fly":
        from groundstation.fly import fly

        out = fly(args.mission, _session_config(args), args.override_energy)
    elif args.command == "bench":
        if args.what == "link":
            from groundstation.bench_link import bench_link

            out = bench_link(seconds=max(args.seconds or 10.0, 5.0))
        elif args.what == "loop":
            from groundstation.bench_loop import bench_loop

            out = bench_loop(seconds=max(args.seconds or 60.0, 10.0))
        else:
            from groundstation.sim.bench import bench_sim

            out = bench_sim(min_s=args.seconds or 3.0)
    else:
        out = _demo(args)
        if not args.json:
            print(out["report"])
            return 0 if out["completed"] else 1
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
