"""`bench loop`: the 100 Hz host loop's telemetry-to-command latency inside the real service
(`beavis-gs serve`, emulated vehicle over UDP) while it holds a hover, first with no clients
(the baseline) and then with WebSocket clients streaming every topic; with `foxglove`, the service
also runs the live Foxglove bridge and a third phase has one Foxglove client subscribed to every
channel (the bridge is in the API process, as the WebSocket stream is: what it may cost the loop
is the machine's CPU, not the loop's process)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable

import httpx
from websockets.sync.client import connect
from websockets.typing import Subprotocol

from groundstation.programs.bench.wsfuzz import fuzz
from groundstation.programs.children import dies_with_parent
from protocols.json_types import JsonObject

TARGET_P99_MS = 2.0
FUZZ_TARGET_RATIO = 1.5  # garbage on the WebSockets may cost the loop's p99 this much of its baseline
FOXGLOVE_SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
SURVEY_TARGET_RATIO = 1.5  # flying a survey (the live map built meanwhile) may cost the loop's p99 this much
RADIO_BUDGET = 0.5  # of the 250 kbps radio
CAMERA_TARGET_RATIO = 1.5  # the camera streaming and the detector tracking may cost the loop's p99 this much
RADIO_SAME = 0.02  # the radio's mean share with the camera on, no more than the hover's by this (it is on Wi-Fi)
SURVEY_MISSION = {  # roofs F (0.2 m) and G (0.5 m) of the block, and the ground round them: about 2 min
    "name": "bench survey", "geofence": {"min": [-5.5, -4.5, 0.0], "max": [5.5, 4.5, 2.8]},
    "recovery": [0.0, 0.0, 1.0], "waypoints": [{"x": 0.0, "y": 0.0, "z": 1.2}], "on_complete": "hold",
    "surveys": [{"polygon": [[-1.8, 0.4], [2.6, 0.4], [2.6, 4.0], [-1.8, 4.0]], "separation_m": 0.75,
                 "speed_mps": 0.3, "after_waypoint": 1}]}


def _client(url: str, rate_hz: float, stop: threading.Event, counts: list[int], i: int) -> None:
    with connect(url.replace("http://", "ws://") + f"/api/v1/ws?rate_hz={rate_hz}", open_timeout=10) as ws:
        while not stop.is_set():
            try:
                json.loads(ws.recv(timeout=0.5))
                counts[i] += 1
            except TimeoutError:
                continue


def _foxglove_client(port: int, stop: threading.Event, counts: dict[str, int]) -> None:
    """A Foxglove client subscribed to every channel the bridge advertises (at connect and later),
    counting the message frames it receives per topic."""
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[FOXGLOVE_SUBPROTOCOL], open_timeout=10,
                 proxy=None) as ws:
        topics: dict[int, str] = {}
        while not stop.is_set():
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if isinstance(frame, bytes):  # opcode 1: message data, then the subscription id (u32 LE)
                if frame[:1] == b"\x01":
                    topic = topics[int.from_bytes(frame[1:5], "little")]
                    counts[topic] = counts.get(topic, 0) + 1
                continue
            msg = json.loads(frame)
            if msg.get("op") == "advertise":  # (each channel's subscription id is its channel id)
                topics.update({ch["id"]: ch["topic"] for ch in msg["channels"]})
                subs = [{"id": ch["id"], "channelId": ch["id"]} for ch in msg["channels"]]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))


class StallProbe:
    """The machine's own scheduling noise: a thread that sleeps 1 ms and notes every wake-up more
    than 10 ms late. No loop on this machine can do better than this; a late tick that overlaps
    one of these stalls was the machine's, not the loop's."""

    def __init__(self, period_s: float = 0.001, late_s: float = 0.01) -> None:
        self.stalls: list[tuple[float, float]] = []  # (from, to), monotonic s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period_s, late_s), daemon=True)

    def _run(self, period_s: float, late_s: float) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            time.sleep(period_s)
            now = time.monotonic()
            if now - last > late_s:
                self.stalls.append((last, now))
            last = now

    def __enter__(self) -> StallProbe:
        self._thread.start()
        return self

    def __exit__(self, *_) -> None:
        self._stop.set()
        self._thread.join()

    def summary(self, t0: float, t1: float, late_ticks: list) -> dict:
        stalls = [(a, b) for a, b in self.stalls if b >= t0 and a <= t1]
        # A tick [sent - latency, sent] overlapping a stall (a 5 ms margin for the probe's own wake-up).
        shared = sum(
            any(a - 0.005 <= sent and sent - ms / 1000.0 <= b + 0.005 for a, b in stalls) for sent, ms in late_ticks
        )
        return {
            "stalls_over_10ms_per_min": round(60.0 * len(stalls) / (t1 - t0), 1),
            "worst_stall_ms": round(1000 * max((b - a for a, b in stalls), default=0.0), 1),
            "late_ticks_during_a_stall": shared,
        }


def start_service(data_dir: str | None = None, vehicles: int = 1) -> tuple[subprocess.Popen[str], str]:
    """`beavis-gs serve` on a free port (its data and logs in `data_dir`, a new temporary one by
    default) flying `vehicles` emulated vehicles, and its URL."""
    proc, url, _ = _start_service(data_dir, vehicles=vehicles)
    return proc, url


def _start_service(data_dir: str | None = None, foxglove: bool = False, world: str | None = None,
                   camera: bool = False, vehicles: int = 1) -> tuple[subprocess.Popen[str], str, int]:
    """As start_service; with `foxglove`, the live Foxglove bridge on a free port too (its port, else
    0); the emulated front camera only with `camera`; `vehicles` emulated vehicles."""
    tmp = data_dir or tempfile.mkdtemp(prefix="beavis-bench-")
    extra = (["--foxglove-port", "0"] if foxglove else []) + (["--world", world] if world else []) + [
        "--sim-camera", "on" if camera else "off", "--vehicles", str(vehicles)]
    proc = subprocess.Popen([sys.executable, "-m", "groundstation", "serve", "--port", "0", "--data-dir", tmp,
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            preexec_fn=dies_with_parent)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    fox = re.search(r"foxglove on ws://127\.0\.0\.1:(\d+)", line) if foxglove else None
    if fox:  # (the Foxglove line comes first)
        line = proc.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    if not m or (foxglove and not fox):
        proc.terminate()
        raise SystemExit("beavis-gs: bench: the service did not start")
    return proc, f"http://127.0.0.1:{m.group(1)}", int(fox.group(1)) if fox else 0


def hover(http: httpx.Client) -> None:
    """Take the lease, calibrate, arm, take off to 1.2 m and settle."""
    http.headers["X-Lease-Id"] = http.post("/lease", json={"pilot": "bench"}).json()["lease_id"]
    while not http.get("/vehicle").json()["calibrated"]:
        time.sleep(0.1)
    http.post("/commands/arm").raise_for_status()
    http.post("/commands/takeoff", json={"height_m": 1.2}).raise_for_status()
    time.sleep(5.0)  # climbed and settled


def _measure(http: httpx.Client, url: str, seconds: float, clients: int, rate_hz: float) -> tuple[JsonObject, ...]:
    """The loop's stats with no clients for a third of `seconds` (at least 10 s), then with the
    clients streaming for `seconds`; each with the machine's own stalls over the same window."""
    baseline_s = max(10.0, seconds / 3.0)
    with StallProbe() as probe:
        t0 = time.monotonic()
        time.sleep(baseline_s)
        idle = http.get("/loop", params={"window_s": baseline_s}).json()
        t1 = time.monotonic()
        stop, counts = threading.Event(), [0] * clients
        threads = [threading.Thread(target=_client, args=(url, rate_hz, stop, counts, i), daemon=True)
                   for i in range(clients)]
        for t in threads:
            t.start()
        time.sleep(seconds)
        loaded = http.get("/loop", params={"window_s": seconds}).json()
        t2 = time.monotonic()
        stop.set()
        for t in threads:
            t.join(timeout=5)
    idle["machine"] = probe.summary(t0, t1, idle.pop("late"))
    loaded["machine"] = probe.summary(t1, t2, loaded.pop("late"))
    loaded["ws_messages_per_s_per_client"] = [round(c / seconds, 1) for c in counts]
    return idle, loaded


def _phase(http: httpx.Client, seconds: float, client: Callable[[threading.Event], None]) -> JsonObject:
    """The loop's stats over `seconds` while `client(stop)` runs on a thread of its own (and no
    other client), with the machine's own stalls over the same window."""
    stop = threading.Event()
    with StallProbe() as probe:
        t0 = time.monotonic()
        worker = threading.Thread(target=client, args=(stop,), daemon=True)
        worker.start()
        time.sleep(seconds)
        stats = http.get("/loop", params={"window_s": seconds}).json()
        t1 = time.monotonic()
        stop.set()
        worker.join(timeout=30)
    stats["machine"] = probe.summary(t0, t1, stats.pop("late"))
    return dict(stats)


def _foxglove_phase(http: httpx.Client, port: int, seconds: float) -> JsonObject:
    """One Foxglove client subscribed to every channel."""
    counts: dict[str, int] = {}
    stats = _phase(http, seconds, lambda stop: _foxglove_client(port, stop, counts))
    stats["foxglove_messages_per_s"] = round(sum(counts.values()) / seconds, 1)
    stats["foxglove_channels_received"] = sorted(counts)
    return stats


def _fuzz_phase(http: httpx.Client, url: str, seconds: float) -> JsonObject:
    """Bad clients sending garbage to both WebSockets."""
    done: dict[str, int] = {}
    ws_url = url.replace("http://", "ws://")
    stats = _phase(http, seconds, lambda stop: done.update(fuzz(ws_url, 10**9, stop=stop)))
    return {**stats, **done, "frames_per_s": round(done.get("frames_sent", 0) / seconds, 1)}


def _survey_phase(http: httpx.Client, seconds: float) -> JsonObject:
    """A survey of the block's roofs F and G flown from the hover, the live map built meanwhile; the
    radio's share of its 250 kbps once a second over the same window."""
    mid = http.post("/missions", json=SURVEY_MISSION).json()["id"]
    http.post("/commands/start", json={"mission_id": mid}).raise_for_status()
    shares: list[float] = []
    stats = _phase(http, seconds, _radio(http, shares))
    status = http.get("/vehicle").json()
    stats["survey_state"] = status["state"]
    stats["radio_share_max"] = round(max(shares), 4) if shares else None
    stats["radio_share_mean"] = _mean(shares)
    return stats


def _radio(http: httpx.Client, shares: list[float]) -> Callable[[threading.Event], None]:
    """The radio's share of its 250 kbps, once a second into `shares`, until stopped."""
    def sample(stop: threading.Event) -> None:
        while not stop.wait(1.0):
            shares.append(float(http.get("/link").json()["radio_share"]))
    return sample


def _camera_phase(seconds: float) -> JsonObject:
    """A second service, the emulated AI-deck streaming: hovering, then tracking a person walking
    slowly to and fro ahead (the detector on every frame), the radio's share sampled meanwhile."""
    proc, url, _ = _start_service(camera=True)
    try:
        http = httpx.Client(base_url=url + "/api/v1", timeout=15)
        hover(http)
        http.post("/inject/person", json={"person_id": 1, "x": 2.5, "y": -1.0, "heading_deg": 90.0,
                                          "speed_mps": 0.2, "length_m": 2.0}).raise_for_status()
        time.sleep(2.0)
        http.post("/commands/track", json={"lost_after_s": 60.0}).raise_for_status()
        shares: list[float] = []
        stats = _phase(http, seconds, _radio(http, shares))
        stats["state_during"] = http.get("/vehicle").json()["state"]
        stats["radio_share_mean"] = _mean(shares)
        http.post("/commands/land")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    return stats


def _mean(values: list[float]) -> float | None:
    return round(sum(values) / len(values), 4) if values else None


def _ratio(p99: float | None, p99_idle: float | None) -> float | None:
    return round(p99 / p99_idle, 3) if p99_idle and p99 else None


def _against(stats: JsonObject, p99_idle: float | None, target: float,
             also: bool) -> tuple[JsonObject, float | None]:
    """A phase's figures with its p99's ratio to the baseline's, met when within `target` and `also`."""
    ratio = _ratio(stats["latency_ms"]["p99"], p99_idle)
    return {**stats, "target_ratio_vs_baseline": target,
            "met": bool(ratio is not None and ratio <= target and also)}, ratio


def bench_loop(seconds: float = 60.0, clients: int = 5, rate_hz: float = 30.0,
               foxglove: bool = False, garbage: bool = False, survey: bool = False,
               camera: bool = False) -> JsonObject:
    """The loop's p99 in a hover: baseline, then with `clients` WebSocket clients; with `foxglove`
    the bridge runs throughout and a phase adds a Foxglove client subscribed to everything; with
    `garbage` bad clients fuzz both WebSockets (ratio to the baseline: 1.5 at most); with `survey`,
    over the built-in block, a survey is flown (the same 1.5); with `camera`, a second service with
    the emulated AI-deck tracks a person (the same 1.5, the radio's share as the hover's)."""
    proc, url, foxglove_port = _start_service(foxglove=foxglove, world="block" if survey else None)
    try:
        http = httpx.Client(base_url=url + "/api/v1", timeout=15)
        hover(http)
        idle, loaded = _measure(http, url, seconds, clients, rate_hz)
        fox = _foxglove_phase(http, foxglove_port, seconds) if foxglove else None
        fuzzed = _fuzz_phase(http, url, seconds) if garbage else None
        surveyed = _survey_phase(http, seconds) if survey else None
        hover_radio: list[float] = []
        if camera:  # (the radio's share hovering, to compare)
            _phase(http, 10.0, _radio(http, hover_radio))
        state = http.get("/vehicle").json()["state"]
        http.post("/commands/land")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    tracked = _camera_phase(seconds) if camera else None
    p99_idle, p99_loaded = idle["latency_ms"]["p99"], loaded["latency_ms"]["p99"]
    out = {
        "baseline": {**idle, "ws_clients": 0},
        "loaded": {**loaded, "ws_clients": clients, "ws_rate_hz": rate_hz},
        "ratio_p99_loaded_vs_baseline": _ratio(p99_loaded, p99_idle),
        "target_p99_ms": TARGET_P99_MS,
        "met": bool(p99_loaded is not None and p99_loaded <= TARGET_P99_MS and loaded["late_ticks"] == 0),
        "met_outside_machine_stalls": bool(p99_loaded is not None and p99_loaded <= TARGET_P99_MS
                                           and loaded["late_ticks"] == loaded["machine"]["late_ticks_during_a_stall"]),
        "state_during": state,
        "note": "latency = telemetry sample received (cflib callback) -> motor command handed to the link, in the "
                "flight process; the web server runs in its own process",
        "foxglove_bridge": foxglove,  # (with it, the baseline and loaded phases run with the bridge on, unwatched)
    }
    if fox is not None:
        p99_fox = fox["latency_ms"]["p99"]
        out["foxglove"] = {**fox, "ws_clients": 0, "foxglove_clients": 1,
                           "met": bool(p99_fox is not None and p99_fox <= TARGET_P99_MS and fox["late_ticks"] == 0),
                           "met_outside_machine_stalls": bool(
                               p99_fox is not None and p99_fox <= TARGET_P99_MS
                               and fox["late_ticks"] == fox["machine"]["late_ticks_during_a_stall"])}
        out["ratio_p99_foxglove_vs_baseline"] = _ratio(p99_fox, p99_idle)
    if fuzzed is not None:
        out["fuzz"], out["ratio_p99_fuzz_vs_baseline"] = _against(fuzzed, p99_idle, FUZZ_TARGET_RATIO, True)
    if surveyed is not None:
        radio = surveyed["radio_share_max"]
        out["survey"], out["ratio_p99_survey_vs_baseline"] = _against(
            {**surveyed, "radio_budget": RADIO_BUDGET}, p99_idle, SURVEY_TARGET_RATIO,
            radio is not None and radio <= RADIO_BUDGET)
    if tracked is not None:
        before, radio = _mean(hover_radio), tracked["radio_share_mean"]
        out["camera"], out["ratio_p99_camera_vs_baseline"] = _against(
            {**tracked, "radio_share_mean_hovering": before}, p99_idle, CAMERA_TARGET_RATIO,
            before is not None and radio is not None and radio <= before + RADIO_SAME)
    return out


FLEET_TARGET_RATIO = 1.5  # each of a fleet's vehicles' loop p99 against one vehicle's flying alone


def _window(http: httpx.Client, seconds: float, shares: list[float]) -> JsonObject:
    """One vehicle's loop over the last `seconds`, with its radio's mean share meanwhile."""
    stats = http.get("/loop", params={"window_s": seconds}).json()
    stats.pop("late", None)
    return {**stats, "radio_share_mean": _mean(shares)}


def bench_fleet(seconds: float = 60.0, vehicles: int = 3) -> JsonObject:
    """Each vehicle's loop p99 while `vehicles` hover at once on one station, against one vehicle
    hovering alone on a station of its own (the baseline, measured first, for as long), with each
    vehicle's radio's share of its 250 kbps."""
    alone_proc, alone_url, _ = _start_service()
    try:
        http = httpx.Client(base_url=alone_url + "/api/v1", timeout=15)
        hover(http)
        shares: list[float] = []
        _phase(http, seconds, _radio(http, shares))
        alone = _window(http, seconds, shares)
        http.post("/commands/land")
    finally:
        alone_proc.terminate()
        alone_proc.wait(timeout=30)
    proc, url, _ = _start_service(vehicles=vehicles)
    try:
        ids = [v["id"] for v in httpx.get(url + "/api/v1/vehicles", timeout=15).json()]
        clients = {v: httpx.Client(base_url=f"{url}/api/v1/vehicles/{v}", timeout=15) for v in ids}
        for http in clients.values():
            hover(http)
        radio: dict[str, list[float]] = {v: [] for v in ids}
        stop = threading.Event()
        samplers = [threading.Thread(target=_radio(http, radio[v]), args=(stop,), daemon=True)
                    for v, http in clients.items()]
        with StallProbe() as probe:
            t0 = time.monotonic()
            for t in samplers:
                t.start()
            time.sleep(seconds)
            each = {v: _window(http, seconds, radio[v]) for v, http in clients.items()}
            t1 = time.monotonic()
            stop.set()
        for http in clients.values():
            http.post("/commands/land")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    p99_alone = alone["latency_ms"]["p99"]
    ratios = {v: _ratio(stats["latency_ms"]["p99"], p99_alone) for v, stats in each.items()}
    worst = max((r for r in ratios.values() if r is not None), default=None)
    shares_mean = {v: stats["radio_share_mean"] for v, stats in each.items()}
    return {
        "alone": alone, "vehicles": vehicles, "fleet": {v: {**stats, "ratio_p99_vs_alone": ratios[v]}
                                                         for v, stats in each.items()},
        "machine": probe.summary(t0, t1, []),
        "ratio_p99_worst_vs_alone": worst, "target_ratio": FLEET_TARGET_RATIO,
        "met": bool(worst is not None and worst <= FLEET_TARGET_RATIO),
        "radio_share_mean_per_vehicle": shares_mean,
        "radio_share_if_one_radio": round(sum(x for x in shares_mean.values() if x is not None), 4),
        "note": "each emulated vehicle has a radio of its own (its own emulator and UDP port): "
                "radio_share_if_one_radio is what one 250 kbps Crazyradio would carry for all of them",
    }
