"""The parameter file on disk (groundstation/core/flight/params.py says what is in it): read and
checked for `--params FILE`, written by `tune` as a new file, whole or not at all."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from groundstation.core.flight.params import FlightParams, ParamsError, from_json


def read_params(path: str | Path) -> FlightParams:
    """The parameters in the file at `path` (ParamsError naming the file and what is wrong)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParamsError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ParamsError(f"{path}: not a text file") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ParamsError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:  # (json's decoder recurses once per level)
        raise ParamsError(f"{path}: nested too deeply to be a parameter file") from None
    return from_json(obj, str(path))


def refuse_existing(path: Path) -> None:
    """ParamsError if `path` is taken (a file, a link, a directory) or its directory is missing:
    checked before the work that would fill it."""
    if path.exists() or path.is_symlink():
        raise ParamsError(f"{path} exists already: name another file, nothing was overwritten")
    if not path.parent.is_dir():
        raise ParamsError(f"{path}: no such directory {path.parent}")


def write_params(params: FlightParams, path: Path, provenance: Mapping[str, Any]) -> None:
    """`params` as a new parameter file at `path`: written beside it first and linked into place,
    so a reader never meets half a file and an existing file is never replaced."""
    refuse_existing(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_text(json.dumps(params.to_json(provenance), indent=2) + "\n")
        os.link(tmp, path)
    except FileExistsError:
        raise ParamsError(f"{path} appeared while the parameters were found: nothing was overwritten") from None
    except OSError as exc:
        raise ParamsError(f"{path}: cannot write it: {exc.strerror or exc}") from None
    finally:
        tmp.unlink(missing_ok=True)
