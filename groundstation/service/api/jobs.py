"""Work on a log that can take seconds (recovering, exporting or reporting a large one) as a job,
so that no request holds its client waiting: the request waits WAIT_S for the answer, which it
then gives as it always did; work that takes longer is answered 202 with the job, whose progress
(bytes of the log read, recorder/progress.py) `GET /api/v1/jobs/{id}` tells, and whose answer
`GET /api/v1/jobs/{id}/result` gives once done. A browser that asked for a page gets a page that
shows the progress and reloads until the answer is there. One job runs at a time, the others
wait their turn: log work never takes more than one core from the flight's station."""

from __future__ import annotations

import asyncio
import html
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from fastapi import HTTPException, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response

from groundstation.adapters.recorder.progress import counting
from protocols.states import JobState

WAIT_S = 1.5  # a request answers within this (then 202 and the job), whatever its work takes
KEEP = 32  # finished jobs kept for their answers, newest


@dataclass
class Job:
    id: str
    key: str  # the request it answers (its path and query)
    what: str  # e.g. "report of beavis-...-flight.mcap"
    to_read_bytes: int  # the log's size times the passes the work makes over it
    started_unix_s: float = field(default_factory=time.time)
    read_bytes: int = 0
    answer: Response | None = None
    done: threading.Event = field(default_factory=threading.Event)

    @property
    def state(self) -> JobState:
        if self.answer is None:
            return JobState.RUNNING if self.read_bytes else JobState.WAITING
        return JobState.FAILED if self.answer.status_code >= 400 else JobState.DONE

    @property
    def progress(self) -> float:
        """0..1: what it has read of what it will read (1 once done)."""
        if self.answer is not None:
            return 1.0
        return min(0.99, self.read_bytes / self.to_read_bytes) if self.to_read_bytes else 0.0

    def counted(self, n: int) -> None:
        self.read_bytes += n

    def out(self) -> dict[str, object]:
        return {"job_id": self.id, "what": self.what, "state": self.state, "progress": round(self.progress, 3),
                "started_unix_s": self.started_unix_s, "status_url": f"/api/v1/jobs/{self.id}",
                "result_url": f"/api/v1/jobs/{self.id}/result"}


class Jobs:
    def __init__(self) -> None:
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="log-job")

    def start(self, key: str, what: str, to_read_bytes: int, work: Callable[[], Response]) -> Job:
        """`work()` on the jobs' thread: its Response, or an HTTPException it raises as its answer.
        The same request again (`key`) while its job is not done is that job, not another."""
        with self._lock:
            running = next((j for j in self._jobs.values() if j.key == key and not j.done.is_set()), None)
            if running is not None:
                return running
            job = Job(secrets.token_urlsafe(9), key, what, to_read_bytes)
            self._jobs[job.id] = job
            while len(self._jobs) > KEEP and next(iter(self._jobs.values())).done.is_set():
                self._jobs.popitem(last=False)
        self._pool.submit(self._run, job, work)
        return job

    @staticmethod
    def _run(job: Job, work: Callable[[], Response]) -> None:
        with counting(job.counted):
            try:
                answer = work()
            except HTTPException as exc:
                answer = JSONResponse({"detail": exc.detail}, exc.status_code)
            except Exception as exc:  # noqa: BLE001 - a bug of ours: said as a 500, never a job left running
                answer = JSONResponse({"detail": f"{job.what} failed: {type(exc).__name__}: {exc}"}, 500)
        job.answer = answer
        job.done.set()

    def get(self, job_id: str) -> Job:
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise HTTPException(404, f"no job {job_id!r} (finished jobs are kept for the last {KEEP})")
        return job

    def listing(self) -> list[Job]:
        with self._lock:
            return list(self._jobs.values())

    async def reply(self, job: Job, request: Request, wait_s: float = WAIT_S) -> Response:
        """The job's answer if it comes within `wait_s`, else where to find it."""
        if wait_s > 0:
            await asyncio.to_thread(job.done.wait, wait_s)
        if job.answer is not None:
            return job.answer
        if "text/html" in request.headers.get("accept", ""):
            return _waiting_page(job)
        return JSONResponse(job.out(), 202, headers={"Location": f"/api/v1/jobs/{job.id}", "Retry-After": "1"})

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def _waiting_page(job: Job) -> HTMLResponse:
    """For a browser that followed a link: the progress, reloading into the answer once there."""
    pct = round(100 * job.progress)
    body = (f"<!doctype html><meta charset=utf-8><meta http-equiv=refresh content=\"1; url={job.out()['result_url']}\">"
            f"<title>{pct} % · {html.escape(job.what)}</title><body style=\"font-family:sans-serif;margin:2em\">"
            f"<p>{html.escape(job.what)}: {pct} % read</p><progress max=100 value={pct}></progress>"
            "<p>This page opens the answer once it is ready.</p>")
    return HTMLResponse(body, 202, headers={"Retry-After": "1"})
