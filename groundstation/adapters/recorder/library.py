"""The log directory: which of its files are logs, and the one way from a name to a log's path
(`log_in`), used by every command and endpoint that takes a name, so that none reaches a file
outside the directory."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from groundstation.adapters.recorder.check import LogError, looks_finished

LOG_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*\.mcap$")  # what the recorder names its files
FLIGHT_LOG = re.compile(r"-flight(-\d+)?(\.recovered)?\.mcap$")  # a flight's (its -N when the second's name was taken)


def is_flight(name: str) -> bool:
    """Whether the log called `name` is a flight's (the recorder's flight file, or its recovered
    copy), not the ground file of a session."""
    return FLIGHT_LOG.search(name) is not None


@dataclass(frozen=True)
class LogInfo:
    name: str
    size_bytes: int
    modified_unix_s: float
    finished: bool  # it ends as a finished file does (a killed station's does not: recover it)
    flight: bool  # a flight's log (is_flight), not a session's ground file


def log_in(log_dir: Path, name: str) -> Path:
    """The log called `name` in `log_dir`; LogError for anything else: a path, a name leading out
    of the directory, a link to a file outside it, or no such log."""
    if not LOG_NAME.match(name):
        raise LogError(f"{name!r} is not the name of a log (a file name ending in .mcap, as `logs list` gives it)")
    root = log_dir.resolve()
    path = (root / name).resolve()
    if path.parent != root:
        raise LogError(f"{name!r} leads out of the log directory {log_dir}")
    if not path.is_file():
        raise LogError(f"no log {name!r} in {log_dir}")
    return path


def listing(log_dir: Path) -> list[LogInfo]:
    """The logs of `log_dir`, oldest first (a link out of it, or a name the recorder never gives,
    is not one); `finished` from each file's end, cheap enough for a whole directory."""
    logs = []
    for p in log_dir.glob("*.mcap"):
        try:
            path = log_in(log_dir, p.name)
        except LogError:
            continue
        st = path.stat()
        logs.append(LogInfo(p.name, st.st_size, st.st_mtime, looks_finished(path), is_flight(p.name)))
    return sorted(logs, key=lambda log: (log.modified_unix_s, log.name))
