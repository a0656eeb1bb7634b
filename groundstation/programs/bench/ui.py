"""`bench ui`: what B headless Chromium pages of a real `beavis-gs serve` receive, and what they
cost the flight. The vehicle holds a hover; the 100 Hz loop is measured with no browser (the
baseline), then with B pages open, over the same length of time.

- pose and pane rates: the viser messages each page's WebSocket delivers (the vehicle's position;
  the altitude plot's data), counted as Playwright hands them over;
- latency: from a telemetry sample's arrival at the host (the cflib callback, in the flight
  process) to a page receiving the pose computed from it. The pose is found in the flight's MCAP
  log (read back with CRC checks) by its exact position; the arrival is the tick's command time
  less its loop latency, of the first sample estimated at that position (a vehicle at rest repeats
  one). Both clocks are this machine's CLOCK_MONOTONIC. Playwright's own delivery (browser ->
  driver -> here) is counted in, so the figure is an upper bound;
- the spread: the measurement is cut into `windows` windows of equal length and each figure is
  also given per window (a slow spell of this VM falls in one window, not on the whole run);
- what a frame costs the page, from inside it: the share of its main thread's time in long tasks
  (over 50 ms, the browser's own PerformanceObserver) and the intervals between its animation
  frames (a page drawing in software on a busy machine gets few).

The pages are opened one after another, each given what time software rendering needs to draw."""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import msgspec
import numpy as np
import zstandard
from mcap.reader import make_reader

from groundstation.programs.bench.chromium import launch, open_page
from groundstation.programs.bench.loop import hover, start_service
from protocols.json_types import JsonObject

TARGET_LATENCY_P95_MS = 100.0
TARGET_LOOP_RATIO = 1.5
TARGET_POSE_HZ = 30.0
TARGET_PANE_HZ = 10.0
TARGET_READY_S = 10.0  # a page opened to its Take control answered (issue 24)
LOAD_TIMEOUT_S = 180.0  # a software-rendered page, with others already drawing, can take this long to load
# What a frame costs the page, seen from inside it: its main thread's long tasks (over 50 ms) and the
# intervals between animation frames (a main thread busy drawing in software gives fewer of them).
PAGE_PROBE = """window.__probe = {t0: performance.now(), tasks: [], frames: []};
new PerformanceObserver(list => {
  for (const e of list.getEntries()) window.__probe.tasks.push([e.startTime, e.duration]);
}).observe({type: "longtask"});
(function frame(t) { window.__probe.frames.push(t); requestAnimationFrame(frame); })(performance.now());"""
PROBE_RESET = "window.__probe.t0 = performance.now(); window.__probe.tasks = []; window.__probe.frames = [];"
PROBE_READ = "({...window.__probe, t1: performance.now()})"
VEHICLE_NODE = "/vehicle"
ALTITUDE_SERIES = "separation (m)"  # the altitude plot, told apart from the others by a series' label


def viser_messages(frame: bytes) -> list[JsonObject]:
    """The messages in one server-to-browser frame of viser's wire format (two little-endian
    lengths, zstd-compressed msgpack, then raw buffers): only the msgpack part is read."""
    size, packed = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + packed], max_output_size=size)
    messages: list[JsonObject] = msgspec.msgpack.decode(inner)["messages"]
    return messages


class PageProbe:
    """One page's received poses (monotonic ns, position) and altitude-plot updates."""

    def __init__(self) -> None:
        self.poses: list[tuple[int, tuple[float, ...]]] = []
        self.panes: list[int] = []
        self._plot: str | None = None

    def attach(self, page: Any) -> None:
        page.add_init_script(PAGE_PROBE)
        page.on("websocket", lambda ws: ws.on("framereceived", self.frame))

    def frame(self, payload: bytes | str) -> None:
        t = time.monotonic_ns()
        if isinstance(payload, str):
            return
        for m in viser_messages(payload):
            kind = m.get("type")
            if kind == "SetPositionMessage" and m.get("name") == VEHICLE_NODE:
                self.poses.append((t, tuple(m["position"])))
            elif kind == "GuiUplotMessage" and any(s.get("label") == ALTITUDE_SERIES for s in m["props"]["series"]):
                self._plot = m["uuid"]
            elif kind == "GuiUpdateMessage" and m.get("uuid") == self._plot and "data" in m.get("updates", {}):
                self.panes.append(t)

    def clear(self) -> None:
        self.poses.clear()
        self.panes.clear()


def _arrivals(log_dir: Path) -> dict[tuple[float, ...], int]:
    """Position -> the arrival (monotonic ns) of the first telemetry sample it was estimated from."""
    states: dict[int, tuple[float, ...]] = {}
    latency: dict[int, int] = {}
    for path in log_dir.glob("*.mcap"):
        with open(path, "rb") as f:
            for _, channel, message in make_reader(f, validate_crcs=True).iter_messages(
                    topics=["/flight/state", "/flight/motor_command"]):
                m = json.loads(message.data)
                if channel.topic == "/flight/state":
                    states[m["t_ns"]] = (m["x"], m["y"], m["z"])
                else:
                    latency[m["t_ns"]] = m["tick_latency_ns"]
    first: dict[tuple[float, ...], int] = {}
    for t in sorted(states):
        if t in latency:
            first.setdefault(states[t], t - latency[t])
    return first


def _rate(times_ns: list[int]) -> float:
    """Messages per second between the first and the last received."""
    return (len(times_ns) - 1) / ((times_ns[-1] - times_ns[0]) / 1e9) if len(times_ns) > 1 else 0.0


def _percentile(values: list[float], q: float) -> float | None:
    return round(float(np.percentile(values, q)), 2) if values else None


def _loop_p99(http: httpx.Client, seconds: float) -> tuple[float | None, int]:
    stats = http.get("/loop", params={"window_s": seconds}).json()
    return stats["latency_ms"]["p99"], stats["late_ticks"]


def _with_browsers(url: str, browsers: int, seconds: float, http: httpx.Client) -> tuple[list[PageProbe], dict]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise SystemExit("beavis-gs: bench ui needs Playwright: pip install 'beavis-gs[test]'") from None

    probes = [PageProbe() for _ in range(browsers)]
    outside: list[str] = []
    with sync_playwright() as pw:
        browser = launch(pw)
        try:
            ready_s = _page_ready_s(browser, url, outside)
            http.headers["X-Lease-Id"] = http.post("/lease", json={"pilot": "bench", "takeover": True}).json()[
                "lease_id"]  # (back from the page, for the landing at the end)
            pages = [open_page(browser, url, outside, on_page=probe.attach, timeout_s=LOAD_TIMEOUT_S)
                     for probe in probes]
            pages[0].wait_for_timeout(2000)
            for probe, page in zip(probes, pages, strict=True):
                probe.clear()
                page.evaluate(PROBE_RESET)
            t0 = time.monotonic_ns()
            pages[0].wait_for_timeout(seconds * 1000)  # (Playwright hands events over while it waits)
            p99, late = _loop_p99(http, seconds)
            inside = [page.evaluate(PROBE_READ) for page in pages]
        finally:
            browser.close()
    return probes, {"p99": p99, "late_ticks": late, "requests_off_loopback": outside, "t0_ns": t0,
                    "pages": inside, "page_ready_s": ready_s}


def _page_ready_s(browser: Any, url: str, outside: list[str]) -> float:
    """From opening a page (the first, alone) to its Take control answered (the lease held); the
    lease goes back to the bench when the page closes."""
    t = time.monotonic()
    page = open_page(browser, url, outside, timeout_s=LOAD_TIMEOUT_S, settle_s=0.0)
    page.get_by_role("button", name="Take control").dispatch_event("click")
    page.get_by_text("you hold the lease").wait_for(timeout=LOAD_TIMEOUT_S * 1000)
    ready = round(time.monotonic() - t, 2)
    page.context.close()
    return ready


def _windowed(probes: list[PageProbe], arrivals: dict[tuple[float, ...], int], t0_ns: int, seconds: float,
              windows: int) -> dict[str, list[float | None]]:
    """Per window of seconds / windows: the latency p95 over every page, and the slowest page's
    pose and pane rates."""
    span_ns = seconds * 1e9 / windows
    out: dict[str, list[float | None]] = {"latency_ms_p95": [], "pose_hz_min": [], "pane_hz_min": []}
    for w in range(windows):
        lo, hi = t0_ns + w * span_ns, t0_ns + (w + 1) * span_ns
        poses = [[(t, pos) for t, pos in p.poses if lo <= t < hi] for p in probes]
        panes = [[t for t in p.panes if lo <= t < hi] for p in probes]
        latencies = [(t - arrivals[pos]) / 1e6 for page in poses for t, pos in page if pos in arrivals]
        out["latency_ms_p95"].append(_percentile(latencies, 95))
        out["pose_hz_min"].append(round(min(map(len, poses)) * 1e9 / span_ns, 2))
        out["pane_hz_min"].append(round(min(map(len, panes)) * 1e9 / span_ns, 2))
    return out


def _page_costs(pages: list[JsonObject]) -> dict[str, float | None]:
    """From each page's own probe: the share of its main thread's time in long tasks (their union,
    within the measurement), their count per second, and the intervals between its frames."""
    shares, rates, frames, durations = [], [], [], []
    for p in pages:
        t0, t1 = p["t0"], p["t1"]
        busy, end = 0.0, t0
        for start, duration in sorted(p["tasks"]):
            lo, hi = max(start, end), min(start + duration, t1)
            busy, end = busy + max(0.0, hi - lo), max(end, hi)
        shares.append(busy / (t1 - t0))
        rates.append(len(p["tasks"]) / ((t1 - t0) / 1e3))
        frames += np.diff(p["frames"]).tolist()
        durations += [d for _, d in p["tasks"]]
    return {"page_long_task_share_max": round(max(shares), 3), "page_long_tasks_per_s_max": round(max(rates), 2),
            "page_long_task_ms_p95": _percentile(durations, 95), "page_frame_interval_ms_p50": _percentile(frames, 50),
            "page_frame_interval_ms_p95": _percentile(frames, 95)}


def bench_ui(browsers: int = 3, seconds: float = 20.0, windows: int = 4, vehicles: int = 1) -> JsonObject:
    """The pages' figures on a station of one vehicle; with `vehicles` above one, on a station of
    that many hovering at once too (the pages showing the first), each figure's ratio beside."""
    one = _bench_station(browsers, seconds, windows, 1)
    if vehicles == 1:
        return one
    fleet = _bench_station(browsers, seconds, windows, vehicles)
    keys = ("pose_hz_min", "pane_hz_min", "latency_ms_p95", "loop_p99_ms_loaded", "page_ready_s")
    return {"vehicles": vehicles, "one_vehicle": one, "fleet": fleet,
            "ratios_fleet_vs_one": {k: round(fleet[k] / one[k], 3) if one[k] and fleet[k] is not None else None
                                    for k in keys},
            "met": bool(one["met"] and fleet["met"])}


def _bench_station(browsers: int, seconds: float, windows: int, vehicles: int) -> JsonObject:
    data_dir = Path(tempfile.mkdtemp(prefix="beavis-bench-ui-"))
    proc, url = start_service(str(data_dir), vehicles)
    try:
        http = httpx.Client(base_url=url + "/api/v1", timeout=15)
        hover(http)
        for k in range(2, vehicles + 1):  # (the fleet's others hovering too, each its own loop and link)
            hover(httpx.Client(base_url=f"{url}/api/v1/vehicles/b{k}", timeout=15))
        time.sleep(seconds)
        baseline_p99, baseline_late = _loop_p99(http, seconds)
        probes, loaded = _with_browsers(url, browsers, seconds, http)
        http.post("/commands/land")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    arrivals = _arrivals(data_dir / "logs")
    latencies = [(t - arrivals[pos]) / 1e6 for p in probes for t, pos in p.poses if pos in arrivals]
    received = sum(len(p.poses) for p in probes)
    pose_hz = [_rate([t for t, _ in p.poses]) for p in probes]
    pane_hz = [_rate(p.panes) for p in probes]
    out: JsonObject = {
        "browsers": browsers,
        "vehicles": vehicles,
        "seconds": seconds,
        "pose_hz_p50": _percentile(pose_hz, 50),
        "pane_hz_p50": _percentile(pane_hz, 50),
        "pose_hz_min": round(min(pose_hz), 2),
        "pane_hz_min": round(min(pane_hz), 2),
        "latency_ms_p50": _percentile(latencies, 50),
        "latency_ms_p95": _percentile(latencies, 95),
        "latency_ms_max": _percentile(latencies, 100),
        "poses_matched": f"{len(latencies)}/{received}",
        "loop_p99_ms_baseline": baseline_p99,
        "loop_p99_ms_loaded": loaded["p99"],
        "loop_late_ticks_baseline": baseline_late,
        "loop_late_ticks_loaded": loaded["late_ticks"],
        "requests_off_loopback": loaded["requests_off_loopback"],
        "page_ready_s": loaded["page_ready_s"],
        "windows": _windowed(probes, arrivals, loaded["t0_ns"], seconds, windows),
        **_page_costs(loaded["pages"]),
    }
    ratio = out["loop_p99_ms_loaded"] / baseline_p99 if baseline_p99 and loaded["p99"] is not None else None
    out["ratio_loop_p99_loaded_vs_baseline"] = None if ratio is None else round(ratio, 3)
    out["targets"] = {"latency_ms_p95": TARGET_LATENCY_P95_MS, "loop_p99_ratio": TARGET_LOOP_RATIO,
                      "pose_hz": TARGET_POSE_HZ, "pane_hz": TARGET_PANE_HZ, "page_ready_s": TARGET_READY_S}
    out["met"] = bool(
        latencies and out["latency_ms_p95"] <= TARGET_LATENCY_P95_MS and ratio is not None
        and ratio <= TARGET_LOOP_RATIO and min(pose_hz) >= TARGET_POSE_HZ and min(pane_hz) >= TARGET_PANE_HZ
        and out["page_ready_s"] <= TARGET_READY_S and not out["requests_off_loopback"])
    return out
