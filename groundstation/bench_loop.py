"""`bench loop`: the 100 Hz host loop's telemetry-to-command latency inside the real service
(`beavis-gs serve`, emulated vehicle over UDP) while it holds a hover, first with no clients
(the baseline) and then with WebSocket clients streaming every topic."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import threading
import time

import httpx
from websockets.sync.client import connect

TARGET_P99_MS = 2.0


def _client(url: str, rate_hz: float, stop: threading.Event, counts: list[int], i: int) -> None:
    with connect(url.replace("http://", "ws://") + f"/api/v1/ws?rate_hz={rate_hz}", open_timeout=10) as ws:
        while not stop.is_set():
            try:
                json.loads(ws.recv(timeout=0.5))
                counts[i] += 1
            except TimeoutError:
                continue


def machine_stalls(seconds: float = 10.0, period_s: float = 0.001, late_s: float = 0.01) -> dict:
    """The machine's own scheduling noise, measured before anything else runs: how often a thread
    that sleeps 1 ms wakes more than 10 ms late. No loop on this machine can do better than this."""
    late, last = [], time.monotonic()
    end = last + seconds
    while last < end:
        time.sleep(period_s)
        now = time.monotonic()
        if now - last > late_s:
            late.append(now - last)
        last = now
    return {"seconds": seconds, "wakeups_over_10ms_per_min": round(60.0 * len(late) / seconds, 1),
            "worst_ms": round(1000 * max(late), 1) if late else 0.0}


def bench_loop(seconds: float = 60.0, clients: int = 5, rate_hz: float = 30.0) -> dict:
    noise = machine_stalls()
    tmp = tempfile.mkdtemp(prefix="beavis-bench-")
    proc = subprocess.Popen([sys.executable, "-m", "groundstation.cli", "serve", "--port", "0", "--data-dir", tmp],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", proc.stdout.readline())
        if not m:
            raise SystemExit("beavis-gs: bench loop: the service did not start")
        url = f"http://127.0.0.1:{m.group(1)}"
        http = httpx.Client(base_url=url + "/api/v1", timeout=15)
        http.headers["X-Lease-Id"] = http.post("/lease", json={"pilot": "bench"}).json()["lease_id"]
        while not http.get("/vehicle").json()["calibrated"]:
            time.sleep(0.1)
        http.post("/commands/arm").raise_for_status()
        http.post("/commands/takeoff", json={"height_m": 1.2}).raise_for_status()
        time.sleep(5.0)  # climbed and settled
        baseline_s = max(10.0, seconds / 3.0)
        time.sleep(baseline_s)
        idle = http.get("/loop", params={"window_s": baseline_s}).json()
        stop, counts = threading.Event(), [0] * clients
        threads = [threading.Thread(target=_client, args=(url, rate_hz, stop, counts, i), daemon=True) for i in range(clients)]
        for t in threads:
            t.start()
        time.sleep(seconds)
        loaded = http.get("/loop", params={"window_s": seconds}).json()
        stop.set()
        for t in threads:
            t.join(timeout=5)
        state = http.get("/vehicle").json()["state"]
        http.post("/commands/land")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    p99_idle, p99_loaded = idle["latency_ms"]["p99"], loaded["latency_ms"]["p99"]
    return {
        "baseline": {**idle, "ws_clients": 0},
        "loaded": {**loaded, "ws_clients": clients, "ws_rate_hz": rate_hz,
                   "ws_messages_per_s_per_client": [round(c / seconds, 1) for c in counts]},
        "ratio_p99_loaded_vs_baseline": round(p99_loaded / p99_idle, 3) if p99_idle else None,
        "target_p99_ms": TARGET_P99_MS,
        "met": bool(p99_loaded is not None and p99_loaded <= TARGET_P99_MS and loaded["late_ticks"] == 0),
        "machine_noise": noise,
        "state_during": state,
        "note": "latency = telemetry sample received (cflib callback) -> motor command handed to the link, in the flight "
                "process; the web server runs in its own process",
    }
