"""The `beavis-gs` command line: argument parsing and dispatch to the apps, campaigns, benchmarks
and the emulated firmware.

JSON goes to stdout, progress to stderr, so `beavis-gs campaign faults --json | jq` works.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from firmware_bridge import __main__ as sitl
from groundstation.core.config import (
    BALLOON_DIAMETER_M,
    LINK_TIMEOUT_S,
    PILOT_LOST_ACTIONS,
    RESUME_AFTER_LOSS_S,
    Access,
    SessionConfig,
    camera_uri,
    default_data_dir,
)
from groundstation.core.flight.params import FlightParams, ParamsError
from groundstation.core.vehicles import VEHICLES_MAX
from groundstation.programs.lockstep.campaigns import CAMPAIGNS
from groundstation.programs.lockstep.engine import ENGINES
from protocols.control_lines import THERMAL_SETTINGS
from protocols.world import WORLD_HELP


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


def _record_fps(text: str) -> float | None:
    if text == "all":
        return None
    return _bounded("frames per second", 0.1, 60.0)(text)


def _camera(text: str) -> str:
    try:
        camera_uri(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _params(text: str) -> FlightParams:
    from groundstation.programs.apps.params_file import read_params

    try:
        return read_params(text)
    except ParamsError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


PARAMS_HELP = ("a parameter file (`beavis-gs tune` writes one): our fault detector's thresholds and the "
               "recovery controller's gains; default: the built-in ones")


def _session_args(p: argparse.ArgumentParser, sim_camera: str = "on") -> None:
    p.add_argument("--link", action="append", default=None, metavar="URI",
                   help='"sim" (the default) starts the emulated vehicle; else a cflib URI, e.g. '
                   "radio://0/80/2M/E7E7E7E7E7 (serve: repeat it for several real vehicles, b1, b2, ... in order; "
                   "those on one Crazyradio share its channel and data rate, each at its own address)")
    p.add_argument("--log-dir", default=None, metavar="DIR", help="write the flight log (MCAP) here")
    p.add_argument("--detector", default="beavis", choices=("beavis", "paper"), help="rotor-fault detector")
    p.add_argument("--params", type=_params, default=None, metavar="FILE", help=PARAMS_HELP)
    p.add_argument("--sim-battery-pct", type=_percent, default=100.0, help="emulated vehicle: charge at power-on")
    p.add_argument("--sim-seed", type=int, default=0, help="emulated vehicle: noise seed")
    p.add_argument("--sim-thermal", choices=THERMAL_SETTINGS, default="on",
                   help="emulated vehicle: the downward thermal camera (or one broken from power-on)")
    p.add_argument("--sim-camera", choices=("on", "off"), default=sim_camera,
                   help=f"emulated vehicle: the AI-deck's front camera, streamed on a free loopback port "
                   f"(default {sim_camera})")
    p.add_argument("--camera", type=_camera, default=None, metavar="tcp://HOST:PORT",
                   help="a real AI-deck's image stream (its Wi-Fi streamer answers at tcp://192.168.4.1:5000)")
    p.add_argument("--camera-record-fps", type=_record_fps, default=5.0, metavar="FPS",
                   help="the front camera's frames the flight log keeps per second (default 5; all: every frame)")
    p.add_argument("--world", type=sitl.world_spec, default=None, metavar="WORLD",
                   help=f"{WORLD_HELP}; the station draws its roofs (never its leaks)")
    p.add_argument(
        "--link-timeout-s",
        type=_link_timeout,
        default=LINK_TIMEOUT_S,
        metavar="S",
        help=f"telemetry silence that counts as a lost link (default {LINK_TIMEOUT_S} s; the vehicle's watchdog "
        "stops its motors after beavis.watchdogMs either way)",
    )
    p.add_argument("--resume-after-loss-s", type=_bounded("a time in seconds", 0.0, 60.0, " s"),
                   default=RESUME_AFTER_LOSS_S, metavar="S",
                   help=f"a mission paused by a link loss shorter than this resumes by itself once the vehicle holds "
                   f"again (default {RESUME_AFTER_LOSS_S} s; 0: always wait for the pilot)")


def _pilot_lost(text: str) -> tuple[str | None, str]:
    """`--pilot-lost`: an action, for every vehicle, or one vehicle's (`b2=land`)."""
    vehicle, _, action = text.rpartition("=")
    if action not in PILOT_LOST_ACTIONS:
        raise argparse.ArgumentTypeError(f"{text!r}: the action is one of {', '.join(PILOT_LOST_ACTIONS)} "
                                         "(ID=ACTION: one vehicle's, e.g. b2=land)")
    if "=" in text and not re.fullmatch(r"b[1-9]\d*", vehicle):
        raise argparse.ArgumentTypeError(f"{text!r}: a vehicle is named b1, b2, ... (GET /api/v1/vehicles)")
    return vehicle or None, action


def _every_vehicles(pilot_lost: list[tuple[str | None, str]]) -> str:
    """The pilot-lost action given for every vehicle (the last, as argparse takes a flag again), or "hold"."""
    return next((action for vehicle, action in reversed(pilot_lost) if vehicle is None), "hold")


def _session_config(args: argparse.Namespace, links: int = 1) -> SessionConfig:
    """The session the arguments ask for (the first vehicle's, where `links` > 1 may be given)."""
    given = args.link or ["sim"]
    if len(given) > links:
        raise SystemExit(f"beavis-gs: {args.command} flies one vehicle: give --link once, not {len(given)} times")
    return SessionConfig(link=given[0], detector=args.detector, seed=args.sim_seed,
                         sim_battery_pct=args.sim_battery_pct, sim_thermal=args.sim_thermal,
                         sim_camera=args.sim_camera == "on" and args.camera is None, camera=args.camera,
                         world=args.world,
                         log_dir=args.log_dir, camera_record_fps=args.camera_record_fps,
                         link_timeout_s=args.link_timeout_s,
                         resume_after_loss_s=args.resume_after_loss_s,
                         pilot_lost=_every_vehicles(getattr(args, "pilot_lost", [])), params=args.params)


def _add_campaign(sub: Any) -> None:
    c = sub.add_parser("campaign", help="lockstep batch simulation reproducing one of the paper's evaluations")
    c.add_argument("name", choices=tuple(CAMPAIGNS))
    c.add_argument("--n", type=_positive_int, default=None, help="trials (default keeps each campaign under ~10 s)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument(
        "--wind", type=_wind, default=None, metavar="MPS", help="wind, gusts included, never above this (m/s)"
    )
    c.add_argument("--diameter-cm", type=float, default=None, help="balloon: the ballast this balloon needs")
    c.add_argument("--world", choices=("random", "block"), default=None,
                   help="thermal: survey random blocks (random:SEED+i, the default) or the built-in block each time")
    c.add_argument("--vehicles", type=_positive_int, default=None, metavar="N",
                   help="thermal: also survey each block with N vehicles at once, the survey split between them "
                        "as the station splits a fleet survey (its time against one vehicle's, the merged map's "
                        "figures)")
    c.add_argument("--json", action="store_true", help="print the result as one JSON object (the default output)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--engine", choices=ENGINES, default="local",
                   help="where the flights run: local (this machine's cores, the default) or ray (ray.init() as Ray "
                        "resolves it: RAY_ADDRESS or `ray job submit` put it on a cluster; pip install "
                        "'beavis-gs[ray]'). The same seed gives the same JSON on either")
    c.add_argument("--params", type=_params, default=None, metavar="FILE", help=PARAMS_HELP)
    c.add_argument("--workers", type=_positive_int, default=None,
                   help="local: processes flying at once (default: every core here)")
    c.add_argument("--report", default=None, metavar="FILE.html", help="also write the result as a self-contained "
                   "HTML report: its distributions drawn as the paper's figures are, the paper's figure marked (a new "
                   "file: an existing one is refused before the campaign runs)")


def _add_tune(sub: Any) -> None:
    t = sub.add_parser("tune", help="search our fault detector's thresholds and the recovery controller's gains "
                       "(Ray Tune, Optuna) and write the best set as a parameter file, checked on held-out seeds")
    t.add_argument("--out", required=True, metavar="FILE.json",
                   help="the parameter file to write (a new file: an existing one is refused before anything runs)")
    t.add_argument("--trials", type=_positive_int, default=48, help="sets tried (default 48)")
    t.add_argument("--n", type=_positive_int, default=100,
                   help="fault trials per set tried: 2n flights, half with a motor cut (default 100)")
    t.add_argument("--wind", type=_wind, default=2.5, metavar="MPS", help="the tuning wind (default 2.5 m/s)")
    t.add_argument("--seed", type=int, default=1000, help="the training seed (default 1000)")
    t.add_argument("--held-out-n", type=_positive_int, default=500, help="fault trials of the held-out check")
    t.add_argument("--held-out-seed", type=int, default=0, help="the seed the search never sees (default 0)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument("--report", default=None, metavar="FILE.html",
                   help="also write the run as a report: the search's curve, held-out figures before and after")


def _add_logs(sub: Any) -> None:
    lg = sub.add_parser("logs", help="the recorded flights: list, check, recover, export")
    cmds = lg.add_subparsers(dest="logs_command", required=True)
    ls = cmds.add_parser("list", help="the MCAP files of a log directory, finished or not (JSON)")
    ls.add_argument("--log-dir", default=str(default_data_dir() / "logs"), metavar="DIR")
    ck = cmds.add_parser("check", help="read a file whole with CRC checks against its summary (JSON)")
    ck.add_argument("file", metavar="FILE")
    rc = cmds.add_parser("recover", help="copy what an unfinished file holds into a new finished one "
                         "(the original is never changed); prints the new file's path")
    rc.add_argument("file", metavar="FILE")
    rc.add_argument("-o", "--output", default=None, metavar="OUT",
                    help="the new file (default: FILE's name with .recovered.mcap, beside it)")
    ex = cmds.add_parser("export", help="a time range and some topics of a log, to MCAP or CSV (zipped when several "
                         "topics); prints the new file's path")
    ex.add_argument("name", metavar="NAME", help="a log of the log directory, as `logs list` names it")
    ex.add_argument("--log-dir", default=str(default_data_dir() / "logs"), metavar="DIR")
    ex.add_argument("--topics", default=None, metavar="T1,T2", help="comma-separated topics (default: all)")
    ex.add_argument("--start", type=float, default=None, metavar="S", help="from S seconds after the log's start")
    ex.add_argument("--end", type=float, default=None, metavar="S", help="to S seconds after the log's start")
    ex.add_argument("--format", choices=("mcap", "csv"), default="mcap")
    ex.add_argument("-o", "--output", default=None, metavar="OUT",
                    help="the new file, which must not exist (default: beside the log, named for what was taken)")
    rp = cmds.add_parser("report", help="a flight's log as one self-contained HTML report (plots, phases, summary); "
                         "several logs (a fleet's vehicles' flights) as one fleet summary; prints the new file's path")
    rp.add_argument("file", metavar="FILE", nargs="+")
    rp.add_argument("-o", "--output", default=None, metavar="OUT.html",
                    help="the new file, which must not exist (default: FILE's stem + .report.html, beside it; "
                    "several: the first's stem + .fleet.html)")


def _add_survey(sub: Any) -> None:
    s = sub.add_parser("survey", help="a surveyed flight's thermal map, height map and roofs")
    cmds = s.add_subparsers(dest="survey_command", required=True)
    m = cmds.add_parser("map", help="a flight's log mapped: thermal_map.png, height_map.png, roofs.csv and "
                        "survey.json into DIR (new files: existing ones are refused); the summary as JSON; "
                        "several logs (a fleet survey's vehicles') make one map")
    m.add_argument("file", metavar="LOG.mcap", nargs="+")
    m.add_argument("-o", "--output", default=None, metavar="DIR", help="default: beside the log, <stem>.survey/")
    m.add_argument("--warm-threshold-c", type=float, default=None, metavar="C",
                   help="a roof's warm regions are above this (default: each roof's median + 3 C)")
    m.add_argument("--world", type=sitl.world_spec, default=None, metavar="WORLD",
                   help="compare the roofs found with this world's (the emulated vehicle's, as serve --world)")


def _access_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tls-cert", default=None, metavar="FILE", help="serve HTTPS and WSS with this certificate (PEM)")
    p.add_argument("--tls-key", default=None, metavar="FILE", help="the certificate's private key (PEM)")
    p.add_argument("--allowed-host", action="append", default=[], metavar="NAME",
                   help="a host name browsers may reach the station by, besides loopback's and the bound address "
                   "(repeatable; others get 421: DNS rebinding)")
    p.add_argument("--allow-origin", action="append", default=[], metavar="URL",
                   help="a page of your own (scheme://host:port) that may open the station's WebSockets and send "
                   "it commands (repeatable; other sites' pages get 403)")


def _view_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-shadows", action="store_true", help="the 3D view without shadows: half of a frame's cost "
                   "where the browser draws WebGL in software (no GPU driver)")


def _access(args: argparse.Namespace) -> Access:
    return Access(tls_cert=Path(args.tls_cert) if args.tls_cert else None,
                  tls_key=Path(args.tls_key) if args.tls_key else None,
                  allowed_hosts=tuple(args.allowed_host), allowed_origins=tuple(args.allow_origin))


def _fleet_args(v: argparse.ArgumentParser) -> None:
    """serve's vehicles: how many, their radio and each one's pilot-lost action."""
    v.add_argument("--vehicles", type=int, default=1, metavar="N",
                   help=f"fly N emulated vehicles (1..{VEHICLES_MAX}; with --link sim), each its own emulator, "
                   "flight process, lease and logs, set down 2 m apart: GET /api/v1/vehicles lists them, "
                   "/api/v1/vehicles/ID/... are each one's routes (the page shows the one chosen)")
    v.add_argument("--shared-radio", action="store_true",
                   help="with --vehicles: the emulated vehicles share one emulated Crazyradio's 250 kbps, as real "
                   "ones on one radio do (each its share, the rest lost); the station lowers their thermal "
                   "cameras' rate to fit, saying so, and refuses a fleet that cannot fit at any rate")
    v.add_argument("--pilot-lost", type=_pilot_lost, action="append", default=[], metavar="ACTION|ID=ACTION",
                   help="what the vehicle does in the air when the pilot's page (or leased stream) closes or stops "
                   "answering: hold (the default: a mission paused, holding where it is), continue, return or land; "
                   "ID=ACTION (b2=land) for one of a fleet's vehicles (repeatable)")


def _add_service(sub: Any) -> None:
    v = sub.add_parser("serve", help="the ground-station service: API, WebSocket stream and the live flight session")
    _session_args(v)
    _access_args(v)
    _view_args(v)
    _fleet_args(v)
    v.add_argument("--host", default="127.0.0.1", help="address to bind (anything but loopback needs --token)")
    v.add_argument("--port", type=int, default=8000, help="0 picks a free port (the URL is printed)")
    v.add_argument("--token", default=None, help="require Authorization: Bearer TOKEN on every call and WebSocket "
                   "(a browser opens the UI as /?token=TOKEN)")
    v.add_argument("--open", action="store_true", help="also open the browser at the station's URL")
    v.add_argument("--foxglove-port", type=int, default=None, metavar="PORT",
                   help="also serve the live topics to Foxglove or Lichtblick over the Foxglove WebSocket protocol "
                   "(read-only; 0 picks a free port; the ws:// URL is printed). Off by default")
    v.add_argument("--foxglove-host", default="127.0.0.1", metavar="HOST",
                   help="address the Foxglove bridge binds (default 127.0.0.1, whatever --host is). The Foxglove "
                   "protocol has NO authentication: --token does not protect it, and anything but loopback is "
                   "refused without --token; anyone who reaches the port can watch the flight")
    v.add_argument("--balloon-diameter-cm", type=_bounded("a diameter in cm", 20.0, 300.0, " cm"),
                   default=BALLOON_DIAMETER_M * 100.0,
                   help="the balloon as the 3D view draws it (default 61: the paper's 126.2 g take-off weight)")
    v.add_argument("--data-dir", default=None, metavar="DIR",
                   help="missions (and default logs) live here (default $XDG_DATA_HOME/beavis-gs)")

    r = sub.add_parser("replay", help="serve the same UI and API for a recorded flight, played from its log "
                       "(marked as a replay; every command refused)")
    r.add_argument("file", metavar="FILE", help="a finished (or recovered) flight log, MCAP")
    r.add_argument("--speed", type=_bounded("a speed", 0.1, 10.0), default=1.0, help="times the recorded pace "
                   "(0.1 to 10; the Replay pane changes it too)")
    r.add_argument("--host", default="127.0.0.1", help="address to bind (anything but loopback needs --token)")
    r.add_argument("--port", type=int, default=8000, help="0 picks a free port (the URL is printed)")
    r.add_argument("--token", default=None, help="require Authorization: Bearer TOKEN, as serve does")
    r.add_argument("--open", action="store_true", help="also open the browser at the replay's URL")
    r.add_argument("--balloon-diameter-cm", type=_bounded("a diameter in cm", 20.0, 300.0, " cm"),
                   default=BALLOON_DIAMETER_M * 100.0)
    r.add_argument("--data-dir", default=None, metavar="DIR", help="missions live here (as for serve)")
    _access_args(r)
    _view_args(r)

    f = sub.add_parser("fly", help="fly one mission headless through the live session and print a JSON summary")
    f.add_argument("mission", metavar="MISSION.json")
    _session_args(f, sim_camera="off")  # (headless missions: the camera where tracking asks for it)
    f.add_argument(
        "--override-energy", action="store_true", help="fly even if the pre-flight check says the battery is short"
    )
    f.add_argument("--json", action="store_true", help="print the summary as one JSON object (the default output)")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="beavis-gs", description="Ground station for BEAVIS, the balloon-enabled aerial vehicle."
    )
    sub = ap.add_subparsers(dest="command", required=True)
    _add_campaign(sub)
    _add_tune(sub)
    b = sub.add_parser("bench", help="throughput benchmarks, each against its baseline in the same run")
    b.add_argument("what", choices=("sim", "link", "loop", "ui", "recorder", "world"))
    b.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="measuring time per configuration (sim 3, link 10, loop 60 with a third of it as the baseline, "
        "ui 20 for the baseline and 20 with the browsers, world 5 of vehicle time a world and height)",
    )
    b.add_argument("--browsers", type=int, default=3, help="bench ui: headless Chromium pages to open (default 3)")
    b.add_argument("--foxglove", action="store_true", help="bench loop: serve with the live Foxglove bridge, and add "
                   "a phase with a Foxglove client subscribed to every channel")
    b.add_argument("--fuzz", action="store_true", help="bench loop: add a phase of bad clients sending garbage to "
                   "both WebSockets (target: the loop's p99 within 1.5x of its baseline)")
    b.add_argument("--survey", action="store_true", help="bench loop: add a phase flying a survey over the built-in "
                   "block, its live map built meanwhile (targets: the loop's p99 within 1.5x of its baseline, the "
                   "radio within half its 250 kbps)")
    b.add_argument("--camera", action="store_true", help="bench loop: add a second service with the emulated "
                   "AI-deck, tracking a person (targets: the loop's p99 within 1.5x of the hover's without it, the "
                   "radio's share unchanged)")
    b.add_argument("--vehicles", type=_positive_int, default=1, metavar="N",
                   help="bench loop: N emulated vehicles hovering at once on one station, each one's loop p99 "
                        "against one vehicle's alone (target 1.5x), each one's radio share; bench ui: a station "
                        "of N vehicles beside one of a single vehicle")
    b.add_argument("--json", action="store_true")
    sitl.add_arguments(
        sub.add_parser("sitl", help="the emulated BEAVIS firmware, serving CRTP over UDP as cflib expects")
    )
    _add_service(sub)
    _add_logs(sub)
    _add_survey(sub)
    d = sub.add_parser("demo", help="fly a simulated waypoint mission in the terminal")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--wind", type=_wind, default=0.5, metavar="MPS")
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    return ap


def _print_json(out: Any) -> int:
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


def _campaign(args: argparse.Namespace) -> int:
    from groundstation.programs.apps.campaign import run_campaign

    return _print_json(run_campaign(args.name, n=args.n, seed=args.seed, wind_mps=args.wind,
                                    diameter_cm=args.diameter_cm, report=Path(args.report) if args.report else None,
                                    quiet=args.quiet, world=args.world, engine=args.engine, workers=args.workers,
                                    params=args.params, vehicles=args.vehicles))


def _tune(args: argparse.Namespace) -> int:
    from groundstation.programs.apps.tune import tune

    return _print_json(tune(Path(args.out), trials=args.trials, n=args.n, wind_mps=args.wind, seed=args.seed,
                            held_out_n=args.held_out_n, held_out_seed=args.held_out_seed, quiet=args.quiet,
                            report=Path(args.report) if args.report else None))


def _bench(args: argparse.Namespace) -> int:
    from groundstation.programs.bench import run_bench

    return _print_json(run_bench(args.what, args.seconds, args.browsers, args.foxglove, args.fuzz, args.survey,
                                 args.camera, args.vehicles))


def _serve(args: argparse.Namespace) -> int:
    from groundstation.programs.apps.serve import serve

    data_dir = Path(args.data_dir) if args.data_dir else None
    return serve(args.host, args.port, _session_config(args, links=VEHICLES_MAX), data_dir, args.token, args.open,
                 args.balloon_diameter_cm / 100.0, foxglove_port=args.foxglove_port,
                 foxglove_host=args.foxglove_host, access=_access(args), shadows=not args.no_shadows,
                 vehicles=args.vehicles, shared_radio=args.shared_radio, links=args.link,
                 pilot_lost_by={v: a for v, a in args.pilot_lost if v is not None})


def _replay(args: argparse.Namespace) -> int:
    from groundstation.programs.apps.serve import serve_replay

    data_dir = Path(args.data_dir) if args.data_dir else None
    return serve_replay(Path(args.file), args.host, args.port, data_dir, args.token, args.open,
                        args.balloon_diameter_cm / 100.0, speed=args.speed, access=_access(args),
                        shadows=not args.no_shadows)


def _logs(args: argparse.Namespace) -> int:
    from groundstation.programs.apps import logs

    return logs.run(args)


def _survey(args: argparse.Namespace) -> int:
    from groundstation.programs.apps import survey

    out = survey.run(args)
    return out if isinstance(out, int) else _print_json(out)


def _fly(args: argparse.Namespace) -> int:
    from groundstation.programs.apps.fly import fly

    return _print_json(fly(args.mission, _session_config(args), args.override_energy))


def _demo(args: argparse.Namespace) -> int:
    from groundstation.programs.apps.demo import run_demo

    out = run_demo(seed=args.seed, wind_mps=args.wind)
    if args.json:
        return _print_json(out)
    print(out["report"])
    return 0 if out["completed"] else 1


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "campaign": _campaign, "tune": _tune, "bench": _bench, "sitl": sitl.run, "serve": _serve, "replay": _replay,
    "logs": _logs, "fly": _fly, "demo": _demo, "survey": _survey,
}


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return COMMANDS[args.command](args)


if __name__ == "__main__":
    raise SystemExit(main())
