"""`beavis-gs logs list|check|recover|export|report`: the recorded flights from the command line. Every command
names the problem with a file and exits non-zero on it; none ever changes or replaces a log."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from groundstation.adapters.recorder.check import LogError, looks_finished, recover, verify
from groundstation.adapters.recorder.export import Selection, default_name, export, plan
from groundstation.adapters.recorder.library import listing, log_in
from groundstation.adapters.recorder.progress import READS, counting
from protocols.json_types import JsonObject


def list_logs(log_dir: Path) -> list[JsonObject]:
    """The log directory's logs, oldest first; an unfinished one (a station killed mid-run) says so."""
    if not log_dir.is_dir():
        raise LogError(f"{log_dir}: no such log directory")
    return [{"name": log.name, "size_bytes": log.size_bytes, "finished": log.finished, "flight": log.flight}
            for log in listing(log_dir)]


def check(path: Path) -> JsonObject:
    c = verify(path)
    return {"file": str(path), "messages": c.messages, "per_topic": c.per_topic, "start_ns": c.start_ns,
            "end_ns": c.end_ns, "metadata": sorted(c.metadata)}


def export_log(args: Any) -> Path:
    """`logs export`: the selection written to a new file (never over one); a failed write leaves
    no partial file behind."""
    log_dir = Path(args.log_dir)
    sel = Selection(tuple(t for t in args.topics.split(",") if t) if args.topics is not None else None,
                    args.start, args.end)
    p = plan(log_in(log_dir, args.name), sel, args.format)
    out = Path(args.output) if args.output else p.source.with_name(default_name(p))
    try:
        f = open(out, "xb")
    except FileExistsError:
        raise LogError(f"{out} exists already: name another output (-o), nothing was overwritten") from None
    except OSError as exc:
        raise LogError(f"{out}: cannot write it: {exc.strerror}") from None
    try:
        with f:
            export(p, f)
    except BaseException as exc:
        out.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise LogError(f"{out}: writing it failed ({exc.strerror}); nothing was left behind") from None
        raise
    return out


def report_log(args: Any) -> Path:
    """`logs report`: the flight report of FILE (of several, the fleet summary) written to a new
    file (never over one), beside the (first) FILE unless named."""
    from groundstation.adapters.recorder.fleet_report import fleet_report, fleet_report_name
    from groundstation.adapters.recorder.flight_report import flight_report, report_name

    srcs = [Path(f) for f in args.file]
    out = Path(args.output) if args.output else report_name(srcs[0]) if len(srcs) == 1 else fleet_report_name(srcs)
    if out.exists():
        raise LogError(f"{out} exists already: name another output (-o), nothing was overwritten")
    # (before the file is made: a bad log leaves nothing behind)
    page = flight_report(srcs[0]) if len(srcs) == 1 else fleet_report(srcs)
    try:
        with open(out, "x", encoding="utf-8") as f:
            f.write(page)
    except FileExistsError:
        raise LogError(f"{out} exists already: name another output (-o), nothing was overwritten") from None
    except OSError as exc:
        out.unlink(missing_ok=True)
        raise LogError(f"{out}: cannot write it: {exc.strerror}") from None
    return out


def unfinished_notice(log_dir: Path) -> str | None:
    """What `serve` says at start about files an earlier run left unfinished."""
    if not log_dir.is_dir():
        return None
    left = [p.name for p in sorted(log_dir.glob("*.mcap")) if not p.name.endswith(".recovered.mcap")
            and not looks_finished(p) and not (p.with_name(p.name[:-5] + ".recovered.mcap")).exists()]
    if not left:
        return None
    return (f"beavis-gs: {len(left)} log file(s) in {log_dir} were left unfinished (a station stopped without "
            f"closing them): {', '.join(left)}; `beavis-gs logs recover FILE` makes a readable copy")


@contextmanager
def progress(source: Path, what: str) -> Iterator[None]:
    """A bar on stderr (a terminal's only) of how much of `source` the work has read, as the API's jobs tell it."""
    from tqdm import tqdm

    try:
        total = int(READS[what] * source.stat().st_size)
    except OSError:
        total = 0  # (the work itself names the problem)
    with tqdm(total=total, desc=what, unit="B", unit_scale=True, file=sys.stderr, disable=None, leave=False) as bar:
        with counting(bar.update):
            yield


def run(args: Any) -> int:
    try:
        if args.logs_command == "list":
            out: Any = list_logs(Path(args.log_dir))
        elif args.logs_command == "check":
            out = check(Path(args.file))
        elif args.logs_command == "export":
            with progress(log_in(Path(args.log_dir), args.name), "export"):
                print(export_log(args))  # (the one line on stdout: scripts read it)
            return 0
        elif args.logs_command == "report":
            with progress(Path(args.file[0]), "report"):
                print(report_log(args))  # (the one line on stdout: scripts read it)
            return 0
        else:
            with progress(Path(args.file), "recovery"):
                made, _ = recover(Path(args.file), Path(args.output) if args.output else None)
            print(made)  # (the one line on stdout: scripts read it)
            return 0
    except LogError as exc:
        print(f"beavis-gs: logs {args.logs_command}: {exc}", file=sys.stderr)
        return 1
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0
