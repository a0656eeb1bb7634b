"""`beavis-gs tune`: the search (programs/lockstep/tune.py) run from the command line, its
parameter file written and its account printed as one JSON object. Every refusal (a file that
exists, a directory that does not, seeds that share draws) comes before Ray starts."""

from __future__ import annotations

import sys
from pathlib import Path

from groundstation.core.flight.params import ParamsError
from groundstation.programs.apps.params_file import refuse_existing, write_params
from groundstation.programs.lockstep.engine import EngineError
from protocols.json_types import JsonObject


def tune(out: Path, *, trials: int, n: int, wind_mps: float, seed: int, held_out_n: int, held_out_seed: int,
         quiet: bool, report: Path | None) -> JsonObject:
    from groundstation.programs.lockstep.campaign_report import write_campaign_report
    from groundstation.programs.lockstep.tune import run_tune

    try:
        refuse_existing(out)
        if report is not None:
            refuse_existing(report)
    except ParamsError as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    try:
        params, account = run_tune(trials, n, seed, wind_mps, held_out_n, held_out_seed, quiet)
        # (the provenance: the run's account, less what the file itself says)
        write_params(params, out, {k: v for k, v in account.items() if k not in ("values", "tunable")})
    except (EngineError, ParamsError) as exc:
        raise SystemExit(f"beavis-gs: {exc}") from None
    print(f"beavis-gs: parameter file written to {out}", file=sys.stderr)
    if report is not None:
        try:
            write_campaign_report(account, report)
        except OSError as exc:
            raise SystemExit(f"beavis-gs: --report {report}: cannot write it ({exc}); {out} was written") from None
        print(f"beavis-gs: tuning report written to {report}", file=sys.stderr)
    return account
