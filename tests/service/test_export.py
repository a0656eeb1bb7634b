"""Exports of a real flight's log, through the CLI and through REST: the CSV holds what the MCAP
holds, a range and a topic subset hold exactly their messages, and every bad request (an unknown
topic, an empty range, a damaged or foreign file, a name leading out of the log directory) is
named, answered with exit 1 or a 4xx, and writes nothing."""

from __future__ import annotations

import csv
import hashlib
import http.client
import io
import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import httpx
import pytest
from mcap.reader import make_reader

from groundstation.adapters.recorder.check import verify
from groundstation.adapters.recorder.export import csv_name, flatten
from tests.stations import answer_of, served


def _cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "groundstation", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.fixture
def flight(short_flight: Path) -> Path:
    return short_flight


@pytest.fixture
def logs(flight: Path, tmp_path: Path) -> Path:
    """A log directory holding the flight, beside a file outside it and a link leading there."""
    d = tmp_path / "logs"
    d.mkdir()
    shutil.copy(flight, d / flight.name)
    (tmp_path / "outside.mcap").write_bytes(flight.read_bytes())
    (d / "link.mcap").symlink_to(tmp_path / "outside.mcap")
    return d


def _snapshot(d: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in d.parent.rglob("*") if p.is_file()}


def _json_messages(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    out: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    with open(path, "rb") as f:
        for _s, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "json":
                out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return out


def _text(v: Any) -> str:
    return "" if v is None else ("true" if v else "false") if isinstance(v, bool) else str(v)


def test_the_csv_export_matches_the_mcap_contents(logs: Path, flight: Path) -> None:
    r = _cli("logs", "export", flight.name, "--log-dir", logs, "--format", "csv")
    assert r.returncode == 0, r.stderr
    out = Path(r.stdout.strip())
    assert out.parent == logs and out.suffix == ".zip"
    recorded = _json_messages(flight)
    with zipfile.ZipFile(out) as z:
        assert sorted(z.namelist()) == sorted(csv_name(t) for t in recorded)
        tables = {t: list(csv.reader(io.StringIO(z.read(csv_name(t)).decode()))) for t in recorded}
    assert "x [m]" in tables["/flight/state"][0] and "vbat_v [V]" in tables["/vehicle/battery"][0]
    assert "gyro_z_dps [deg/s]" in tables["/vehicle/telemetry"][0]
    assert "celsius[0] [degC]" in tables["/camera/thermal"][0]
    t0 = min(t for rows in recorded.values() for t, _ in rows)
    for topic, messages in recorded.items():
        head, *rows = tables[topic]
        columns = [re.sub(r" \[.*\]$", "", h) for h in head]
        assert len(rows) == len(messages), topic
        for row, (log_time, data) in zip(rows, messages, strict=True):
            flat: dict[str, Any] = {"log_time_ns": log_time, "time_s": (log_time - t0) / 1e9}
            flatten(data, "", flat)
            assert {c: v for c, v in zip(columns, row, strict=True) if v != ""} == {
                c: _text(v) for c, v in flat.items() if _text(v) != ""}, topic


def test_a_range_and_some_topics_export_exactly_their_messages(logs: Path, flight: Path) -> None:
    r = _cli("logs", "export", flight.name, "--log-dir", logs, "--topics", "/flight/state,/tf", "--start", "2",
             "--end", "5")
    assert r.returncode == 0, r.stderr
    out = Path(r.stdout.strip())
    check = verify(out)
    source = verify(flight)
    assert set(check.per_topic) == {"/flight/state", "/tf"} and check.per_topic["/tf"] > 200
    assert source.start_ns is not None
    lo, hi = source.start_ns + 2_000_000_000, source.start_ns + 5_000_000_000

    def messages(path: Path, within: bool) -> list[tuple[str, int, bytes, str]]:
        with open(path, "rb") as f:
            return [(c.topic, m.log_time, m.data, s.name if s else "") for s, c, m in make_reader(f).iter_messages()
                    if c.topic in ("/flight/state", "/tf") and (not within or lo <= m.log_time <= hi)]

    assert messages(out, False) == messages(flight, True)  # each message's bytes and schema, as recorded
    assert source.metadata.items() <= check.metadata.items() and check.metadata["export"]["source"] == flight.name
    single = _cli("logs", "export", flight.name, "--log-dir", logs, "--format", "csv", "--topics", "/vehicle/battery")
    assert single.returncode == 0 and single.stdout.strip().endswith("-vehicle_battery.csv")


def test_bad_exports_are_named_exit_1_and_write_nothing(logs: Path, flight: Path, tmp_path: Path) -> None:
    (logs / "notes.mcap").write_text("not a log\n")
    data = flight.read_bytes()
    (logs / "cut.mcap").write_bytes(data[: len(data) // 2])
    with open(flight, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2  # (inside a chunk's compressed bytes)
    corrupt = bytearray(data)
    corrupt[middle: middle + 64] = bytes(64)
    (logs / "bent.mcap").write_bytes(bytes(corrupt))
    existing = logs / "taken.mcap"
    existing.write_bytes(b"keep me")
    name = flight.name
    cases: list[tuple[list[str | Path], str]] = [
        ([name, "--topics", "/nope"], "no topic '/nope'"),
        ([name, "--start", "3", "--end", "2"], "backwards"),
        ([name, "--start", "100000"], "after the log ends"),
        ([name, "--topics", "/session/event", "--start", "2.5", "--end", "2.5"], "holds no messages"),
        ([name, "--format", "csv", "--topics", "/tf"], "protobuf views"),
        ([name, "-o", existing], "exists already"),
        (["notes.mcap"], "not an MCAP file"),
        (["cut.mcap"], "cut.mcap"),
        (["bent.mcap"], "bent.mcap"),
        (["../outside.mcap"], "not the name of a log"),
        ([tmp_path / "outside.mcap"], "not the name of a log"),
        (["link.mcap"], "leads out of the log directory"),
        (["..", "--format", "csv"], "not the name of a log"),
        (["missing.mcap"], "no log 'missing.mcap'"),
    ]
    before = _snapshot(logs)
    for args, message in cases:
        r = _cli("logs", "export", *args, "--log-dir", logs)
        assert r.returncode == 1 and message in r.stderr, (args, r.returncode, r.stderr)
        assert "Traceback" not in r.stderr
    assert _snapshot(logs) == before  # nothing written, nothing changed


@pytest.mark.timeout(120)
def test_exports_over_rest_and_no_name_leads_out(logs: Path, flight: Path, tmp_path: Path) -> None:
    (logs / "notes.mcap").write_text("not a log\n")
    secret = (tmp_path / "outside.mcap").read_bytes()
    with served(tmp_path) as (url, _):
        api = f"{url}/api/v1/logs"
        r = answer_of(httpx.get(f"{api}/{flight.name}/export", params={"format": "csv", "topics": "/vehicle/battery"}))
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
        assert "-vehicle_battery.csv" in r.headers["content-disposition"]
        cli = _cli("logs", "export", flight.name, "--log-dir", logs, "--format", "csv", "--topics", "/vehicle/battery")
        assert r.content == Path(cli.stdout.strip()).read_bytes()  # the same export either way
        z = answer_of(httpx.get(f"{api}/{flight.name}/export", params={"format": "csv"}))
        assert z.status_code == 200 and z.headers["content-type"] == "application/zip" and z.content[:2] == b"PK"
        m = answer_of(httpx.get(f"{api}/{flight.name}/export", params={"topics": "/tf", "start_s": 1, "end_s": 2}))
        assert m.status_code == 200 and m.content[:8] == b"\x89MCAP0\r\n"
        for params, message in (({"topics": "/nope"}, "/nope"), ({"start_s": 5, "end_s": 1}, "backwards"),
                                ({"format": "csv", "topics": "/scene"}, "protobuf")):
            bad = answer_of(httpx.get(f"{api}/{flight.name}/export", params=params))
            assert bad.status_code == 422 and message in bad.json()["detail"], (params, bad.text)
        bad = answer_of(httpx.get(f"{api}/notes.mcap/export"))
        assert bad.status_code == 422 and "not an MCAP file" in bad.json()["detail"]
        growing = logs / "growing.mcap"  # a log still being written (no footer yet), growing mid-download
        size = (24 << 20) + 12345  # (more than the sockets between hold: the server still reads it)
        growing.write_bytes(flight.read_bytes()[:size].ljust(size, b"\0"))
        with httpx.stream("GET", f"{api}/growing.mcap") as r:
            chunks = r.iter_bytes()
            body = next(chunks)
            with growing.open("ab") as f:
                f.write(bytes(1 << 20))
            body += b"".join(chunks)
        assert int(r.headers["content-length"]) == len(body) == size and body[:8] == b"\x89MCAP0\r\n"
        host, port = url.removeprefix("http://").split(":")
        for path in ("link.mcap", "link.mcap/export", "..%2Foutside.mcap", "..%2Foutside.mcap/export",
                     "%2e%2e%2Foutside.mcap/report", "../outside.mcap", "../../outside.mcap/export",
                     "..%2F..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd/export"):
            conn = http.client.HTTPConnection(host, int(port), timeout=10)  # (sent as written: no normalising)
            conn.request("GET", f"/api/v1/logs/{path}")
            answer = conn.getresponse()
            body = answer.read()
            conn.close()
            assert 400 <= answer.status < 500, (path, answer.status)
            assert secret[:64] not in body and b"root:" not in body, path


def test_damaged_logs_raise_only_log_error(logs: Path, flight: Path, tmp_path: Path) -> None:
    """Fuzzed: a small real log with bytes changed, cut or inserted anywhere is either still whole
    or a LogError naming it, for the check, the recovery and the export alike; nothing else escapes."""
    import random

    from groundstation.adapters.recorder.check import LogError, recover
    from groundstation.adapters.recorder.export import Selection, export, plan

    r = _cli("logs", "export", flight.name, "--log-dir", logs, "--topics", "/flight/state,/session/event,/tf",
             "--start", "1", "--end", "2")
    data = Path(r.stdout.strip()).read_bytes()
    rng = random.Random(18)
    outcomes = {"whole": 0, "refused": 0}
    for i in range(300):
        bent = bytearray(data)
        at = rng.randrange(len(bent))
        if i % 3 == 0:
            bent[at: at + rng.randint(1, 16)] = rng.randbytes(rng.randint(1, 16))
        elif i % 3 == 1:
            del bent[at:]
        else:
            bent[at:at] = rng.randbytes(rng.randint(1, 8))
        path = tmp_path / f"fuzz{i}.mcap"
        path.write_bytes(bytes(bent))
        try:
            export(plan(path, Selection(), "csv"), io.BytesIO())
            outcomes["whole"] += 1
        except LogError as exc:
            assert path.name in str(exc)
            outcomes["refused"] += 1
        try:
            recover(path)
        except LogError:
            pass
    assert outcomes["refused"] > 100, outcomes
