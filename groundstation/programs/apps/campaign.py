"""`beavis-gs campaign NAME`: one of the paper's evaluations as a lockstep batch simulation, its
result as one JSON object, and with `report` also as a self-contained HTML page. Every refusal
(an option the campaign does not take, a report file that exists) comes before the campaign runs."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from groundstation.core.flight.params import FlightParams
from groundstation.programs.lockstep import campaigns
from groundstation.programs.lockstep.campaign_report import write_campaign_report
from groundstation.programs.lockstep.campaigns import CAMPAIGNS
from groundstation.programs.lockstep.engine import Engine, EngineError
from protocols.json_types import JsonObject


def _refuse(name: str, diameter_cm: float | None, report: Path | None, world: str | None, engine: str,
            params: FlightParams | None, vehicles: int | None = None) -> None:
    """SystemExit naming what cannot be done, before anything runs."""
    if name == "balloon" and (params is not None or engine != "local"):
        given = "--params" if params is not None else f"--engine {engine}"
        raise SystemExit(f"beavis-gs: {given}: the balloon campaign is arithmetic, it flies nothing")
    if diameter_cm is not None and name != "balloon":
        raise SystemExit(f"beavis-gs: --diameter-cm applies to the balloon campaign only, not {name!r}")
    if world is not None and name != "thermal":
        raise SystemExit(f"beavis-gs: --world applies to the thermal campaign only, not {name!r}")
    if vehicles is not None and name != "thermal":
        raise SystemExit(f"beavis-gs: --vehicles applies to the thermal campaign only, not {name!r}")
    if report is not None and not report.parent.is_dir():
        raise SystemExit(f"beavis-gs: --report {report}: no such directory {report.parent}")
    if report is not None and (report.exists() or report.is_symlink()):
        raise SystemExit(f"beavis-gs: --report {report} exists already: name another file, nothing was run")


def run_campaign(name: str, *, n: int | None = None, seed: int = 0, wind_mps: float | None = None,
                 diameter_cm: float | None = None, report: Path | None = None, quiet: bool = False,
                 world: str | None = None, engine: str = "local", workers: int | None = None,
                 params: FlightParams | None = None, vehicles: int | None = None) -> JsonObject:
    """The campaign's result, with its name, where it ran and its wall time; `n` and `wind_mps`
    default to the campaign's own."""
    spec = CAMPAIGNS[name]
    _refuse(name, diameter_cm, report, world, engine, params, vehicles)
    try:
        where = Engine(engine, workers, quiet, f"campaign {name}")
    except EngineError as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    wind = spec.default_wind_mps if wind_mps is None else wind_mps
    kwargs: JsonObject = (
        {"diameter_cm": diameter_cm}
        if name == "balloon"
        else {"n": n or spec.default_n, "seed": seed, "wind_mps": wind, "engine": where}
    )
    if world is not None:
        kwargs["world"] = world
    if params is not None:
        kwargs["params"] = params
    if vehicles is not None:
        kwargs["vehicles"] = vehicles
    t0 = time.perf_counter()
    try:
        result = campaigns.run(name, **kwargs)
    except (ValueError, EngineError) as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    result["campaign"] = name
    result["engine"] = engine
    if where.retried:
        result["retried"] = where.retried  # the chunks a dead worker had, flown again
    result["wall_s"] = round(time.perf_counter() - t0, 2)
    if report is not None:
        _write_report(result, report)
    return result


def _write_report(result: JsonObject, path: Path) -> None:
    try:
        write_campaign_report(result, path)
    except FileExistsError:
        raise SystemExit(f"beavis-gs: --report {path} exists already (it appeared during the campaign): "
                         "nothing was overwritten") from None
    except OSError as exc:
        raise SystemExit(f"beavis-gs: --report {path}: cannot write it: {exc.strerror}") from None
    print(f"beavis-gs: campaign report written to {path}", file=sys.stderr)
