"""The flight logs in the log directory: the list, each MCAP file for download, and exports of a
time range and some topics (MCAP, or CSV zipped when several). A name reaches only a log of the
log directory (`library.log_in`: no path, no way out, no link out). An unfinished log (a station
killed mid-flight) is recovered into a new file beside it, as `logs recover` does. Recovering,
exporting and reporting run as jobs (api/jobs.py): a large log is answered 202 and the job."""

from __future__ import annotations

import dataclasses
import io
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO, Literal

from fastapi import HTTPException, Query, Request
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response, StreamingResponse

from groundstation.adapters.recorder.check import LogError, looks_finished, recover, recovered_name
from groundstation.adapters.recorder.export import Selection, default_name, export, plan
from groundstation.adapters.recorder.flight_report import flight_report
from groundstation.adapters.recorder.library import is_flight, listing, log_in
from groundstation.adapters.recorder.progress import READS
from groundstation.adapters.recorder.survey import log_products
from groundstation.service.api.deps import StationDep
from groundstation.service.api.models import JobOut, LogOut, Problem
from groundstation.service.api.routers import ERRORS, router
from groundstation.service.api.station import Station

routes = router("logs")
JOB = {"model": JobOut, "description": "taking longer than a moment: the job (poll its status_url, then fetch "
       "its result_url); a browser asking for text/html gets a page that reloads into the answer"}
MEDIA = {".mcap": "application/octet-stream", ".csv": "text/csv", ".zip": "application/zip"}
SURVEY_FILES = {"thermal_png": ("thermal_map.png", "image/png"), "height_png": ("height_map.png", "image/png"),
                "csv": ("roofs.csv", "text/csv")}


def log_of(station: Station, name: str) -> Path:
    """The log called `name`, or 404 (an unknown name and one leading out answer alike)."""
    log_dir = station.settings.log_dir
    try:
        if log_dir is None:
            raise LogError("no log directory")
        return log_in(log_dir, name)
    except LogError:
        raise HTTPException(404, f"no log {name!r}") from None


def _unusable(source: Path, exc: LogError) -> HTTPException:
    """A 422 saying why the log cannot be used, naming it without the log directory's path."""
    return HTTPException(422, str(exc).replace(str(source.parent) + "/", ""))


@routes.get("/logs", response_model=list[LogOut])
def logs(station: StationDep) -> list[LogOut]:
    log_dir = station.settings.log_dir
    if log_dir is None or not log_dir.exists():
        return []
    return [LogOut(**dataclasses.asdict(log)) for log in listing(log_dir)]


@routes.post(
    "/logs/{name}/recover",
    response_model=LogOut,
    status_code=201,
    responses={202: JOB, 404: {"model": Problem},
               409: {"model": Problem, "description": "the recovered file exists already"},
               422: {"model": Problem, "description": "not an MCAP file, or nothing whole in it"}},
)
async def log_recover(name: str, station: StationDep, request: Request) -> Response:
    """Every whole chunk of an unfinished log into `<name>.recovered.mcap` beside it (the original
    is never changed, an existing file never replaced). Taking longer than a moment: 202 and a job."""
    source = log_of(station, name)

    def work() -> Response:
        if recovered_name(source).exists():
            raise HTTPException(409, f"{recovered_name(source).name} exists already: nothing was overwritten")
        try:
            made, _ = recover(source)
        except LogError as exc:
            raise _unusable(source, exc) from None
        st = made.stat()
        out = LogOut(name=made.name, size_bytes=st.st_size, modified_unix_s=st.st_mtime, finished=True,
                     flight=is_flight(made.name))
        return JSONResponse(out.model_dump(), 201)

    return await as_job(station, request, "recovery", name, [source], work)


async def as_job(station: Station, request: Request, kind: str, name: str, sources: list[Path],
                 work: Callable[[], Response]) -> Response:
    """`work` (a `kind` of READS, over the logs `sources`) as a job: its answer, or 202 and the job
    if it takes longer than a moment."""
    size = sum(p.stat().st_size for p in sources)
    job = station.jobs.start(f"{request.method} {request.url.path}?{request.url.query}", f"{kind} of {name}",
                             int(READS[kind] * size), work)
    return await station.jobs.reply(job, request)


@routes.get(
    "/logs/{name}",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/octet-stream": {}}, "description": "the MCAP file"},
        404: {"model": Problem},
        **ERRORS,
    },
)
def log_file(name: str, station: StationDep) -> Response:
    """The MCAP file. The log still being written is sent as it stands when asked for (an
    unfinished file, which `logs recover` makes whole); FileResponse reads to the end of a file
    that grows meanwhile, past the Content-Length it declared, and the transfer breaks."""
    path = log_of(station, name)
    if looks_finished(path):
        return FileResponse(path, media_type="application/octet-stream", filename=name)
    file = path.open("rb")
    size = os.fstat(file.fileno()).st_size
    return StreamingResponse(_first_bytes(file, size), media_type="application/octet-stream",
                             headers={"Content-Length": str(size),
                                      "Content-Disposition": f'attachment; filename="{name}"'})


def _first_bytes(file: BinaryIO, size: int, chunk: int = 1 << 16) -> Iterator[bytes]:
    """The first `size` bytes of `file`, which it closes."""
    with file:
        while size > 0 and (data := file.read(min(chunk, size))):
            size -= len(data)
            yield data


@routes.get(
    "/logs/{name}/export",
    response_class=Response,
    responses={
        200: {"content": {m: {} for m in MEDIA.values()}, "description": "the export, named in Content-Disposition"},
        202: JOB,
        404: {"model": Problem},
        422: {"model": Problem, "description": "an unknown topic, an empty range, or a damaged log"},
        **ERRORS,
    },
)
async def log_export(
    name: str,
    station: StationDep,
    request: Request,
    format: Literal["mcap", "csv"] = "mcap",  # noqa: A002 - the query parameter's name
    topics: str | None = Query(None, description="comma-separated topics (default: all)"),
    start_s: float | None = Query(None, description="from this many seconds after the log's start"),
    end_s: float | None = Query(None, description="to this many seconds after the log's start"),
) -> Response:
    source = log_of(station, name)
    sel = Selection(tuple(t for t in topics.split(",") if t) if topics is not None else None, start_s, end_s)

    def work() -> Response:
        try:
            p = plan(source, sel, format)
            buf = io.BytesIO()
            export(p, buf)
        except LogError as exc:
            raise _unusable(source, exc) from None
        out = default_name(p)
        return Response(buf.getvalue(), media_type=MEDIA[Path(out).suffix],
                        headers={"Content-Disposition": f'attachment; filename="{out}"'})

    return await as_job(station, request, "export", name, [source], work)


@routes.get(
    "/logs/{name}/report",
    response_class=HTMLResponse,
    responses={
        200: {"content": {"text/html": {}}, "description": "the flight report: one self-contained HTML page"},
        202: JOB,
        404: {"model": Problem},
        422: {"model": Problem, "description": "not an MCAP log, a damaged one, or one with no flight in it"},
        **ERRORS,
    },
)
async def log_report(name: str, station: StationDep, request: Request) -> Response:
    source = log_of(station, name)

    def work() -> Response:
        try:
            page = flight_report(source)
        except LogError as exc:
            raise _unusable(source, exc) from None
        return HTMLResponse(page)

    return await as_job(station, request, "report", name, [source], work)


@routes.get(
    "/logs/{name}/survey",
    response_class=Response,
    responses={
        200: {"content": {"application/json": {}, "image/png": {}, "text/csv": {}},
              "description": "the survey's summary and roof table (json: the default, with the other formats' URLs), "
                             "its thermal or height map (PNG, the roofs outlined, the scale beside it), or the roof "
                             "table (CSV, units in the header)"},
        202: JOB,
        404: {"model": Problem},
        422: {"model": Problem, "description": "not a flight's log, a damaged one, or one with no thermal frames"},
        **ERRORS,
    },
)
async def log_survey(
    name: str,
    station: StationDep,
    request: Request,
    format: Literal["json", "thermal_png", "height_png", "csv"] = "json",  # noqa: A002 - the query parameter's name
    warm_threshold_c: float | None = Query(None, description="warm regions are above this (default: each roof's "
                                           "median + 3 C)"),
) -> Response:
    """The flight's survey, mapped from its log as `beavis-gs survey map` does: the thermal map,
    the height map, the roofs found and their figures. With the station's `--world`, each roof
    found is set against the world's."""
    source = log_of(station, name)
    world = station.world_roofs

    def work() -> Response:
        try:
            files = log_products(source, warm_threshold_c, world)
        except LogError as exc:
            raise _unusable(source, exc) from None
        if format in SURVEY_FILES:
            file, media = SURVEY_FILES[format]
            return Response(files[file], media_type=media,
                            headers={"Content-Disposition": f'inline; filename="{Path(name).stem}.{file}"'})
        body = json.loads(files["survey.json"])
        query = "" if warm_threshold_c is None else f"&warm_threshold_c={warm_threshold_c}"
        body["urls"] = {k: f"{request.url.path}?format={k}{query}" for k in SURVEY_FILES}
        return JSONResponse(body)

    return await as_job(station, request, "survey", name, [source], work)
