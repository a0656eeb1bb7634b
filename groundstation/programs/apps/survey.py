"""`beavis-gs survey map LOG.mcap [LOG.mcap ...] [-o DIR]`: a recorded flight's thermal map,
height map and roof table (recorder/survey.py), written to DIR (default: beside the log,
`<stem>.survey/`); the summary as JSON on stdout. Several logs (a fleet survey's vehicles') make
one map."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from groundstation.adapters.recorder.check import LogError
from groundstation.adapters.recorder.survey import map_logs, write_products
from groundstation.programs.apps.logs import progress
from protocols.json_types import JsonObject
from protocols.world import WorldError, load, outlines


def run(args: Any) -> JsonObject | int:
    paths = [Path(f) for f in args.file]
    path = paths[0]
    out_dir = Path(args.output) if args.output else path.with_name(path.stem + ".survey")
    try:
        world = outlines(load(args.world)) if args.world else ()
        with progress(path, "survey"):
            result = map_logs(paths, args.warm_threshold_c, world)
        written = write_products(result, out_dir)
    except (LogError, WorldError) as exc:
        print(f"beavis-gs: survey map: {exc}", file=sys.stderr)
        return 1
    return {"out_dir": str(out_dir), "files": [p.name for p in written], **result.summary()}
