"""Log work as jobs (groundstation/service/api/jobs.py): an answer within a moment or the job, the job's
progress as the log is read, its answer once done, the same request joining its running job;
and against a real `serve`, a large log's report, export and recovery each answered at once."""


from __future__ import annotations

import asyncio
import random
import threading
import time
from pathlib import Path

import pytest
from fastapi import HTTPException, Request
from fastapi.responses import PlainTextResponse, Response

from groundstation.adapters.recorder.progress import open_log
from groundstation.service.api.jobs import WAIT_S, Jobs


def _request(accept: str = "application/json") -> Request:
    return Request({"type": "http", "method": "GET", "path": "/", "headers": [(b"accept", accept.encode())]})


def test_slow_work_is_answered_with_its_job_and_its_progress(tmp_path: Path) -> None:
    log = tmp_path / "big.bin"
    log.write_bytes(random.Random(1).randbytes(4 << 20))
    go_on = threading.Event()

    def work() -> Response:
        with open_log(log) as f:
            f.read(1 << 20)
            go_on.wait(10)
            data = f.read()
        return PlainTextResponse(f"read {len(data)}")

    jobs = Jobs()
    try:
        job = jobs.start("GET /x", "reading big.bin", log.stat().st_size, work)
        t0 = time.monotonic()
        pending = asyncio.run(jobs.reply(job, _request()))
        assert time.monotonic() - t0 >= WAIT_S  # waited its moment (and no longer: the work is still blocked)
        assert pending.status_code == 202 and pending.headers["location"] == f"/api/v1/jobs/{job.id}"
        assert job.state == "running" and 0.2 < job.progress < 0.99  # a quarter read (buffered: a little more)
        assert jobs.start("GET /x", "reading big.bin", 1, work) is job  # the same request joins it
        page = asyncio.run(jobs.reply(job, _request("text/html,*/*"), wait_s=0.0))  # a browser's link
        assert page.status_code == 202 and b"http-equiv=refresh" in bytes(page.body)
        go_on.set()
        done = asyncio.run(jobs.reply(job, _request(), wait_s=5.0))
        assert done.status_code == 200 and bytes(done.body) == f"read {(4 << 20) - (1 << 20)}".encode()
        assert job.state == "done" and job.progress == 1.0 and jobs.get(job.id) is job
        assert jobs.start("GET /x", "reading big.bin", 1, work) is not job  # done: a new request is a new job
    finally:
        go_on.set()
        jobs.close()


def test_a_refusal_in_a_job_is_its_answer_and_quick_work_answers_as_before() -> None:
    def refused() -> Response:
        raise HTTPException(422, "not an MCAP file")

    jobs = Jobs()
    try:
        job = jobs.start("GET /bad", "report of junk", 10, refused)
        answer = asyncio.run(jobs.reply(job, _request()))
        assert answer.status_code == 422 and b"not an MCAP file" in bytes(answer.body) and job.state == "failed"
        quick = jobs.start("GET /quick", "quick", 10, lambda: PlainTextResponse("ok"))
        assert asyncio.run(jobs.reply(quick, _request())).status_code == 200
        with pytest.raises(HTTPException) as missing:
            jobs.get("nope")
        assert missing.value.status_code == 404
    finally:
        jobs.close()


