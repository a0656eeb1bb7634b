"""The flight logs in the log directory: the list, and each MCAP file for download."""

from __future__ import annotations

import re

from fastapi import HTTPException
from fastapi.responses import FileResponse

from groundstation.api.deps import StationDep
from groundstation.api.models import LogOut, Problem
from groundstation.api.routers import ERRORS, router

api = router("logs")
_LOG_NAME = re.compile(r"^[A-Za-z0-9._-]+\.mcap$")  # a bare file name: no way out of the log directory


@api.get("/logs", response_model=list[LogOut])
def logs(station: StationDep) -> list[LogOut]:
    log_dir = station.settings.log_dir
    if log_dir is None or not log_dir.exists():
        return []
    return [
        LogOut(name=p.name, size_bytes=p.stat().st_size, modified_unix_s=p.stat().st_mtime)
        for p in sorted(log_dir.glob("*.mcap"))
    ]


@api.get(
    "/logs/{name}",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/octet-stream": {}}, "description": "the MCAP file"},
        404: {"model": Problem},
        **ERRORS,
    },
)
def log_file(name: str, station: StationDep) -> FileResponse:
    log_dir = station.settings.log_dir
    if log_dir is None or not _LOG_NAME.match(name) or not (log_dir / name).is_file():
        raise HTTPException(404, f"no log {name!r}")
    return FileResponse(log_dir / name, media_type="application/octet-stream", filename=name)
