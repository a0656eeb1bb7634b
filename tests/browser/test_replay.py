"""`beavis-gs replay`: a real flight's log played into the same UI, in a real Chromium. The pose
the page receives follows the log (each one a recorded position, in the recorded order, across
the flight); the replay is marked as one, and every command is refused; play, pause, a jump and
the speed work through the API the Replay pane uses."""


from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest
from mcap.reader import make_reader

from groundstation.programs.bench.ui import PageProbe, viser_messages
from tests.pages import chromium, eventually, screenshot


@contextmanager
def replayed(log: Path, tmp_path: Path, *args: str) -> Iterator[str]:
    """`beavis-gs replay` on a free loopback port; its URL. Stopped (SIGTERM) and reaped after."""
    err = open(tmp_path / "replay.stderr", "w")
    proc = subprocess.Popen([sys.executable, "-m", "groundstation", "replay", str(log), "--port", "0",
                             "--data-dir", str(tmp_path / "data"), *args], stdout=subprocess.PIPE, stderr=err,
                            text=True, start_new_session=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:\d+", line)
        assert m and "REPLAY" in line, f"{line!r}: {(tmp_path / 'replay.stderr').read_text()[-2000:]}"
        yield m.group(0)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            assert proc.wait(timeout=20) == 0
        finally:
            if proc.poll() is None:
                proc.kill()
            err.close()


@pytest.fixture
def flight(short_flight: Path) -> Path:
    return short_flight


def _recorded(path: Path) -> list[tuple[int, tuple[float, ...]]]:
    """Each /flight/state's log time and position, in log-time order."""
    with open(path, "rb") as f:
        return [(m.log_time, tuple(json.loads(m.data)[k] for k in "xyz"))
                for _s, _c, m in make_reader(f, validate_crcs=True).iter_messages(topics=["/flight/state"])]


@pytest.mark.timeout(180)
def test_a_replay_drives_the_ui_and_the_pose_follows_the_log(flight: Path, tmp_path: Path) -> None:
    states = _recorded(flight)
    order = {pos: i for i, (_, pos) in enumerate(states)}
    one_s = next(i for i, (t, _) in enumerate(states) if t >= states[0][0] + 1_000_000_000)
    probe = PageProbe()
    with replayed(flight, tmp_path, "--speed", "2") as url, chromium() as browser:
        api = httpx.Client(base_url=url + "/api/v1", timeout=10)
        api.post("/replay", json={"playing": False, "position_s": 0.0})
        drawn: set[str] = set()  # the scene nodes the page was sent

        def listen(page: Any) -> None:
            probe.attach(page)
            page.on("websocket", lambda ws: ws.on("framereceived", lambda frame: drawn.update(
                str(m.get("name", "")) for m in (viser_messages(frame) if isinstance(frame, bytes) else []))))

        page = browser.page(url, on_page=listen)
        eventually(lambda: page.get_by_text(re.compile(r"REPLAY of")).count() > 0, 10, "the Replay pane")
        probe.clear()
        assert api.post("/replay", json={"playing": True}).json()["playing"]
        eventually(lambda: not api.get("/replay").json()["playing"], 30, "the replay played to its end")
        page.wait_for_timeout(500)
        poses = [order.get(tuple(p)) for _, p in probe.poses]
        shown = [i for i in poses if i is not None]
        assert len(shown) > 100 and len(shown) > 0.9 * len(poses), (len(shown), len(poses))  # each a recorded one
        assert all(b >= a for a, b in zip(shown, shown[1:], strict=False))  # in the recorded order
        assert shown[0] < 0.1 * len(states) and shown[-1] == len(states) - 1  # from the start to the last
        assert page.get_by_text("REPLAY: a recorded flight").count() > 0
        assert {"/plan/wp0", "/plan/wp1"} <= drawn  # the flight's mission, from the log, in the scene
        assert page.get_by_role("button", name="EMERGENCY STOP").first.is_disabled()
        assert page.locator("#beavis-estop").is_disabled()
        screenshot(page, "replay")

        probe.clear()  # a jump back to 1 s: the scene is there at once, and plays on from there
        api.post("/replay", json={"position_s": 1.0, "playing": True, "speed": 1.0})
        page.wait_for_timeout(3000)  # (Playwright hands events over while it is called)
        moved = [order[tuple(p)] for _, p in probe.poses if order.get(tuple(p), len(states) - 1) < len(states) - 1]
        assert moved and one_s - 5 <= moved[0] <= one_s + 30, (moved[:3], one_s)  # (not the end's resting pose)
        lease = api.post("/lease", json={"pilot": "tester"}).json()["lease_id"]
        for path in ("/commands/arm", "/commands/emergency_stop"):
            r = api.post(path, headers={"X-Lease-Id": lease})
            assert r.status_code == 409 and "replay" in r.json()["detail"], (path, r.text)
        assert api.get("/vehicle").json()["replay"] is True
        assert api.post("/replay", json={"position_s": 1e6}).status_code == 422
        assert api.post("/replay", json={"speed": 50}).status_code == 422
    assert browser.outside == []
