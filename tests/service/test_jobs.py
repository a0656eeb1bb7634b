"""Log work as jobs (groundstation/service/api/jobs.py): an answer within a moment or the job, the job's
progress as the log is read, its answer once done, the same request joining its running job;
and against a real `serve`, a large log's report, export and recovery each answered at once."""


from __future__ import annotations

import random
import shutil
import time
from pathlib import Path

import httpx
import pytest

from groundstation.adapters.recorder.check import verify
from groundstation.adapters.recorder.logfile import LogClock, LogFile
from protocols.messages import Telemetry
from tests.stations import SCRIPT, answer_of, served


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


@pytest.mark.alone  # (three jobs' CPU work on a 6 MB log: 45 s with the cores, 160 s shared three ways)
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
