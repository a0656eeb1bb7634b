"""`beavis-gs logs list|recover|check`: the recorded flights from the command line. Every command
names the problem with a file and exits non-zero on it; none ever changes or replaces a log."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from groundstation.recorder.check import LogError, looks_finished, recover, verify


def list_logs(log_dir: Path) -> list[dict[str, Any]]:
    """The log directory's MCAP files, oldest first; `finished` from their ends (cheap), so an
    unfinished one, a station killed mid-run, stands out."""
    if not log_dir.is_dir():
        raise LogError(f"{log_dir}: no such log directory")
    return [{"name": p.name, "size_bytes": p.stat().st_size, "finished": looks_finished(p)}
            for p in sorted(log_dir.glob("*.mcap"), key=lambda p: p.stat().st_mtime)]


def check(path: Path) -> dict[str, Any]:
    c = verify(path)
    return {"file": str(path), "messages": c.messages, "per_topic": c.per_topic, "start_ns": c.start_ns,
            "end_ns": c.end_ns, "metadata": sorted(c.metadata)}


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


def run(args: Any) -> int:
    try:
        if args.logs_command == "list":
            out: Any = list_logs(Path(args.log_dir))
        elif args.logs_command == "check":
            out = check(Path(args.file))
        else:
            made, _ = recover(Path(args.file), Path(args.output) if args.output else None)
            print(made)  # (the one line on stdout: scripts read it)
            return 0
    except LogError as exc:
        print(f"beavis-gs: logs {args.logs_command}: {exc}", file=sys.stderr)
        return 1
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0
