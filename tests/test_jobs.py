"""Log work as jobs (groundstation/api/jobs.py): an answer within a moment or the job, the job's
progress as the log is read, its answer once done, the same request joining its running job;
and against a real `serve`, a large log's report, export and recovery each answered at once."""

from __future__ import annotations

import asyncio
import random
import shutil
import threading
import time
from pathlib import Path

import httpx
import pytest
from fastapi import HTTPException, Request
from fastapi.responses import PlainTextResponse, Response

from groundstation.api.jobs import WAIT_S, Jobs
from groundstation.recorder.check import verify
from groundstation.recorder.logfile import LogClock, LogFile
from groundstation.recorder.progress import open_log
from protocols.messages import Telemetry
from tests.service import SCRIPT, answer_of, served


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


def _big_log(path: Path, messages: int = 120_000) -> None:
    """A long ground log of telemetry, little of it compressible (a day's station, say)."""
    rng = random.Random(7)
    log = LogFile(path, LogClock())
    t0 = time.monotonic_ns()
    for i in range(messages):
        log.add(Telemetry.TOPIC, Telemetry(t_ns=t0 + i * 10_000_000, t_vehicle_ms=i * 10, gyro_z_dps=rng.gauss(0, 1),
                                           acc_x_g=rng.gauss(0, 0.01), acc_y_g=rng.gauss(0, 0.01),
                                           acc_z_g=rng.gauss(1, 0.01), zrange_mm=rng.randint(0, 4000),
                                           flow_dx=rng.randint(-50, 50), flow_dy=rng.randint(-50, 50),
                                           flow_squal=rng.randint(0, 255), vbat_v=rng.uniform(3.5, 4.2), last_seq=i))
        if i % 5000 == 0:
            log.flush()
    log.close()


@pytest.mark.realtime
@pytest.mark.timeout(300)
def test_work_on_a_large_log_never_holds_its_client(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    big = logs / "beavis-20261201-090000-ground.mcap"
    _big_log(big)
    assert big.stat().st_size > 6e6 and verify(big).messages == 120_000
    cut = logs / "beavis-20261201-100000-flight.mcap"
    shutil.copyfile(big, cut)
    with open(cut, "r+b") as f:
        f.truncate(big.stat().st_size * 2 // 3)  # a killed station's: no footer
    with served(tmp_path) as (url, _):
        api = url + "/api/v1"
        asked = [httpx.get(f"{api}/logs/{big.name}/export", params={"format": "csv"}),
                 httpx.get(f"{api}/logs/{big.name}/report"),
                 httpx.post(f"{api}/logs/{cut.name}/recover", headers=SCRIPT)]
        for r in asked:
            assert r.status_code == 202, (r.request.url, r.status_code)  # answered at once, with its job
            job = r.json()
            assert job["state"] in ("waiting", "running") and r.headers["location"] == job["status_url"]
        listed = httpx.get(f"{api}/jobs").json()
        assert {j["what"] for j in listed} >= {f"export of {big.name}", f"report of {big.name}",
                                                f"recovery of {cut.name}"}
        seen: dict[str, list[tuple[str, float]]] = {r.json()["job_id"]: [] for r in asked}
        deadline = time.monotonic() + 120
        while any(not states or states[-1][0] in ("waiting", "running") for states in seen.values()):
            assert time.monotonic() < deadline, seen
            for job_id, states in seen.items():
                now = httpx.get(f"{api}/jobs/{job_id}").json()
                states.append((now["state"], now["progress"]))
            time.sleep(0.2)
        for states in seen.values():  # (fractional progress mid-read: the in-process test above)
            progress = [p for _, p in states]
            assert progress == sorted(progress) and progress[-1] == 1.0, states  # it only goes forward, to done
        assert any(state == "waiting" for states in seen.values() for state, _ in states)  # one at a time
        export, report, recovered = (answer_of(r) for r in asked)
        assert export.status_code == 200 and export.headers["content-type"].startswith("text/csv")
        assert export.text.count("\n") == 120_001  # the header, then every message
        assert report.status_code == 422 and "flight" in report.json()["detail"]  # a ground log: no flight in it
        assert recovered.status_code == 201 and recovered.json()["finished"]
        assert verify(logs / recovered.json()["name"]).messages > 0
