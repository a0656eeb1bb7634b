"""The live Foxglove bridge end to end: a real `beavis-gs serve --foxglove-port 0` and a Foxglove
WebSocket client (the protocol by hand, over `websockets`) that sees the channels advertised,
subscribes, and decodes the message frames; and the refusal to expose it unauthenticated."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from websockets.sync.client import connect
from websockets.sync.connection import Connection
from websockets.typing import Subprotocol

from groundstation.adapters.recorder.foxglove import TF
from tests.stations import _status, descendants

SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
LEGACY = Subprotocol("foxglove.websocket.v1")  # @foxglove/ws-protocol's name
MESSAGE_DATA = 0x01


@contextmanager
def served_foxglove(tmp_path: Path, *args: str) -> Iterator[tuple[str, int]]:
    """`serve --port 0 --foxglove-port 0` (as tests/service.py's `served`, whose first line is the
    serving one; here the Foxglove line comes first). Yields (base_url, foxglove_port); on exit
    SIGTERM, and no child may be left."""
    camera = () if any(a.startswith("--sim-camera") for a in args) else ("--sim-camera", "off")  # (as `served`)
    cmd = [sys.executable, "-m", "groundstation", "serve", "--port", "0", "--foxglove-port", "0",
           "--data-dir", str(tmp_path / "data"), "--log-dir", str(tmp_path / "logs"), *args, *camera]
    err_path = tmp_path / "serve.stderr"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True)
        kids: set[int] = set()
        try:
            assert proc.stdout is not None
            first, second = proc.stdout.readline(), proc.stdout.readline()
            fox = re.match(r"beavis-gs: foxglove on ws://127\.0\.0\.1:(\d+) ", first)
            http = re.match(r"beavis-gs: serving on http://127\.0\.0\.1:(\d+)/", second)
            assert fox and http, f"serve printed {first!r}, {second!r}; stderr: {err_path.read_text()[-3000:]}"
            kids = descendants(proc.pid)
            yield f"http://127.0.0.1:{http.group(1)}", int(fox.group(1))
        finally:
            kids |= descendants(proc.pid)
            proc.send_signal(signal.SIGTERM)
            try:
                assert proc.wait(timeout=20) == 0, err_path.read_text()[-3000:]
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
                if proc.stdout is not None:
                    proc.stdout.close()
            deadline = time.monotonic() + 5
            while any(Path(f"/proc/{k}").exists() and "zombie" not in _status(k) for k in kids):
                assert time.monotonic() < deadline, f"processes left behind: {kids}"
                time.sleep(0.1)


def _json_op(ws: Connection, op: str, timeout_s: float = 10.0) -> dict[str, Any]:
    """The next JSON message with this op (others, and any binary frame, are skipped)."""
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0:
        frame = ws.recv(timeout=left)
        if isinstance(frame, str) and (msg := json.loads(frame))["op"] == op:
            return msg
    raise AssertionError(f"no {op} within {timeout_s} s")


def _message_data(ws: Connection, want: set[int], timeout_s: float = 10.0) -> dict[int, tuple[int, bytes]]:
    """The first message-data frame for each subscription id of `want`: {id: (log time ns, payload)}."""
    got: dict[int, tuple[int, bytes]] = {}
    deadline = time.monotonic() + timeout_s
    while want - got.keys():
        left = deadline - time.monotonic()
        assert left > 0, f"no message for subscriptions {want - got.keys()} within {timeout_s} s"
        frame = ws.recv(timeout=left)
        if isinstance(frame, bytes):
            opcode, sub_id, log_time = struct.unpack_from("<BIQ", frame)
            assert opcode == MESSAGE_DATA
            got.setdefault(sub_id, (log_time, frame[13:]))
    return got


@pytest.mark.alone  # (the emulated front camera on: its renderer and detector take more than a core of two)
def test_foxglove_client_sees_subscribes_and_receives_the_live_topics(tmp_path):
    with served_foxglove(tmp_path, "--sim-camera", "on") as (_url, port):
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10, proxy=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = _json_op(ws, "serverInfo")
            assert info["name"] == "beavis-gs"
            assert info["capabilities"] == []  # read-only: no client publishing, parameters or services
            channels = {ch["topic"]: ch for ch in _json_op(ws, "advertise")["channels"]}
            for topic in ("/flight/state", "/vehicle/telemetry", "/session/event", TF, "/scene", "/log"):
                assert topic in channels, sorted(channels)  # advertised at connect, before any was needed
            state, tf, front = channels["/flight/state"], channels[TF], channels["/camera/front"]
            assert (front["encoding"], front["schemaName"]) == ("protobuf", "foxglove.CompressedImage")
            assert channels["/camera/front/detections"]["schemaName"] == "foxglove.ImageAnnotations"
            assert "/camera/front/frame" not in channels  # (the frames as images only, never base64 JSON)
            assert (state["encoding"], state["schemaName"], state["schemaEncoding"]) == \
                ("json", "beavis.FlightState", "jsonschema")
            assert set(json.loads(state["schema"])["properties"]) >= {"t_ns", "x", "y", "z", "yaw", "mode"}
            assert (tf["encoding"], tf["schemaName"]) == ("protobuf", "foxglove.FrameTransform")
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 11, "channelId": state["id"]}, {"id": 12, "channelId": tf["id"]},
                {"id": 13, "channelId": front["id"]}]}))
            frames = _message_data(ws, {11, 12, 13})
    log_time, payload = frames[11]
    fs = json.loads(payload)
    assert {"t_ns", "x", "y", "z", "vx", "vy", "vz", "yaw", "sep", "mode"} <= set(fs)
    assert all(isinstance(fs[k], float) for k in ("x", "y", "z", "yaw")) and isinstance(fs["mode"], int)
    assert abs(log_time - time.time_ns()) < 60e9  # the wall clock, as in the logs, not the monotonic t_ns
    assert frames[12][1]  # (protobuf: its content is the recorder tests' to check)
    image = frames[13][1]  # (a foxglove.CompressedImage: the deck's JPEG inside, its format named)
    assert b"\xff\xd8\xff" in image and b"\xff\xd9" in image and b"jpeg" in image


def test_unsubscribe_stops_the_messages_and_older_clients_get_in_too(tmp_path):
    with served_foxglove(tmp_path) as (_url, port):
        # Lichtblick and every @foxglove/ws-protocol client offer only the protocol's older name.
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[LEGACY], open_timeout=10, proxy=None) as old:
            assert old.subprotocol == LEGACY
            assert _json_op(old, "serverInfo")["name"] == "beavis-gs"
            channels = {ch["topic"]: ch for ch in _json_op(old, "advertise")["channels"]}
            old.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 5, "channelId": channels["/flight/state"]["id"]}]}))
            assert "x" in json.loads(_message_data(old, {5})[5][1])
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10, proxy=None) as ws:
            channels = {ch["topic"]: ch for ch in _json_op(ws, "advertise")["channels"]}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels["/vehicle/telemetry"]["id"]}]}))
            _message_data(ws, {1})
            ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [1]}))
            time.sleep(0.5)  # what was on its way
            while True:
                try:
                    ws.recv(timeout=0.2)
                except TimeoutError:
                    break
            with pytest.raises(TimeoutError):
                ws.recv(timeout=1.0)


@pytest.mark.alone  # (two emulators and two flight processes)
def test_a_fleets_vehicles_each_have_their_own_topics_and_frames_in_one_room(tmp_path):
    with served_foxglove(tmp_path, "--vehicles", "2", "--sim-thermal", "off") as (_url, port):
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10, proxy=None) as ws:
            channels = {ch["topic"]: ch for ch in _json_op(ws, "advertise")["channels"]}
            for v in ("b1", "b2"):
                for topic in ("/flight/state", "/vehicle/telemetry", TF, "/scene", "/log", "/survey/thermal_map"):
                    assert f"/{v}{topic}" in channels, sorted(channels)
            assert "/flight/state" not in channels and TF not in channels  # (every topic names its vehicle)
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": k, "channelId": channels[topic]["id"]} for k, topic in
                enumerate(("/b1/flight/state", "/b2/flight/state", f"/b1{TF}", f"/b2{TF}"), 1)]}))
            frames = _message_data(ws, {1, 2, 3, 4})
    (b1, b2) = (json.loads(frames[k][1]) for k in (1, 2))
    assert abs(b1["y"]) < 0.2 and abs(b2["y"] - 2.0) < 0.2, (b1, b2)  # (each its own vehicle: b2 set down 2 m on)
    assert b"room" in frames[3][1] and b"b1/beavis" in frames[3][1]  # (room -> b1/beavis, as protobuf strings)
    assert b"room" in frames[4][1] and b"b2/beavis" in frames[4][1]


def _refused(tmp_path: Path, *args: str) -> str:
    """serve with these arguments must exit non-zero at once; its stderr."""
    r = subprocess.run([sys.executable, "-m", "groundstation", "serve", "--port", "0", "--data-dir",
                        str(tmp_path / "data"), *args], capture_output=True, text=True, timeout=30)
    assert r.returncode != 0 and not r.stdout, (r.returncode, r.stdout, r.stderr)
    return r.stderr


def test_foxglove_off_loopback_needs_a_token(tmp_path):
    err = _refused(tmp_path, "--foxglove-port", "0", "--foxglove-host", "0.0.0.0")
    assert "refusing to serve Foxglove on 0.0.0.0 without --token" in err and "no authentication" in err
    err = _refused(tmp_path, "--host", "0.0.0.0", "--foxglove-port", "0")
    assert "refusing to serve on 0.0.0.0 without --token" in err


def test_a_taken_foxglove_port_is_reported(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        err = _refused(tmp_path, "--foxglove-port", str(port))
    assert f"cannot serve Foxglove on 127.0.0.1:{port}" in err, err
