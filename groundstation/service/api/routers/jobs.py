"""Log work that took longer than a moment (api/jobs.py): its progress, and its answer once done."""

from __future__ import annotations

from fastapi import Request
from fastapi.responses import Response

from groundstation.service.api.deps import StationDep
from groundstation.service.api.models import JobOut, Problem
from groundstation.service.api.routers import router

routes = router("jobs")


@routes.get("/jobs", response_model=list[JobOut])
def list_jobs(station: StationDep) -> list[JobOut]:
    """The log work of this run, oldest first (finished ones kept for their answers)."""
    return [JobOut.model_validate(job.out()) for job in station.jobs.listing()]


@routes.get("/jobs/{job_id}", response_model=JobOut, responses={404: {"model": Problem}})
def get_job(job_id: str, station: StationDep) -> JobOut:
    return JobOut.model_validate(station.jobs.get(job_id).out())


@routes.get("/jobs/{job_id}/result", response_class=Response,
         responses={200: {"description": "the answer the request would have given (its own status and type)"},
                    202: {"model": JobOut, "description": "not done yet"}, 404: {"model": Problem}})
async def job_result(job_id: str, station: StationDep, request: Request) -> Response:
    return await station.jobs.reply(station.jobs.get(job_id), request, wait_s=0.0)
