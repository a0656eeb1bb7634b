"""Tracking mode through the real link and the real stream: `serve` with the emulated AI-deck, a
person walking in front of the vehicle, tracked from REST; the person kept in view and followed,
the flight log holding the frames and the boxes in Foxglove's messages (CRC-checked), the flight
report's Tracking section, and a target lost for longer than asked making the vehicle hold and
say so."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from groundstation.adapters.recorder.flight_report import flight_report
from tests.stations import Pilot, follow, is_event, served
from tests.waiting import eventually

pytestmark = pytest.mark.alone  # (the deck's renderer and the detector take more than a core of two)

WALK = {"person_id": 1, "x": 2.5, "y": -1.5, "heading_deg": 90.0, "speed_mps": 0.6, "length_m": 6.0}


def _foxglove(path: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f, validate_crcs=True).iter_messages():
            if schema is not None and schema.name.startswith("foxglove."):
                out.setdefault(f"{channel.topic} {schema.name}", []).append(message.data)
    return out


@pytest.mark.timeout(240)
def test_a_walking_person_is_tracked_through_the_real_link_and_logged(tmp_path: Path) -> None:
    with served(tmp_path, "--sim-camera", "on") as (url, _):
        pilot = Pilot(url, "alice")
        stream = pilot.stream("/tracking/detections,/camera/front/stats,/session/event", rate_hz=50)
        pilot.wait_calibrated()
        pilot.ok("POST", "/commands/arm")
        pilot.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        eventually(lambda: pilot.status()["state"] == "holding", 20, "in the air")
        time.sleep(3.0)  # (up at its height)
        pilot.ok("POST", "/inject/person", json={**WALK, "speed_mps": 0.0})
        time.sleep(1.5)
        assert pilot.ok("POST", "/commands/track", json={"target": "largest"})["state"] == "tracking"
        pilot.ok("POST", "/inject/person", json=WALK)
        started = time.monotonic()  # (the clock the station stamps with)
        seen: list[dict] = []
        stats: list[dict] = []
        while time.monotonic() - started < WALK["length_m"] / WALK["speed_mps"] + 2.0:
            msg = json.loads(stream.recv(timeout=10))
            if msg["topic"] == "/tracking/detections":
                seen.append(msg["data"])
            elif msg["topic"] == "/camera/front/stats":
                stats.append(msg["data"])
        assert pilot.status()["state"] == "tracking"
        walked = [d for d in seen if d["frame_t_ns"] >= (started + 1.0) * 1e9]
        tracked = [((d["track_x0"][i] + d["track_x1"][i]) / 2 / d["width"] - 0.5, d["track_unseen_s"][i] == 0.0)
                   for d in walked if d["target_id"] in d["track_id"] for i in [d["track_id"].index(d["target_id"])]]
        found = [offset for offset, detected in tracked if detected]
        # In view: the target tracked on most frames of the walk and detected on most (a person out of
        # the frame is never found), its centre in the frame on every frame and near the middle more
        # often than not (how near is the campaign's measure; 0.1-0.13 at most was seen, loaded or not).
        assert len(tracked) >= 0.8 * len(walked) > 10 and len(found) >= 0.7 * len(walked), (len(tracked), len(found))
        assert max(abs(v) for v, _ in tracked) < 0.5 and sorted(abs(v) for v in found)[len(found) // 2] < 0.35
        x, y, _ = pilot.truth()["position_m"]
        end = (WALK["x"], WALK["y"] + WALK["length_m"])
        assert math.dist((x, y), end) < 4.0 and y > 0.5  # (followed along the walk, not left behind: 3.4 m seen)
        # The deck kept streaming, losing nothing, at most of its 15 fps over the walk (a one-second
        # window's count dips when the other tests' stations take both cores: 7 was seen).
        rate = (stats[-1]["frames"] - stats[0]["frames"]) / ((stats[-1]["t_ns"] - stats[0]["t_ns"]) * 1e-9)
        assert stats[-1]["connected"] and rate >= 8 and stats[-1]["dropped"] == 0, (rate, stats[-1])

        # Lost: the person moved behind the vehicle, out of view; the vehicle holds and says so.
        pilot.ok("POST", "/commands/track", json={"target": "largest", "lost_after_s": 1.0})
        pilot.ok("POST", "/inject/person", json={"person_id": 1, "x": x - 3.0, "y": y - 3.0})
        (lost,) = [m["data"] for m in follow(stream, lambda m: is_event(m, kind="target"), 15)][-1:]
        assert "target lost" in lost["reason"] and lost["severity"] == "warning", lost
        eventually(lambda: pilot.status()["state"] == "holding", 5, "holding once the target is lost")
        pilot.ok("POST", "/commands/land")
        eventually(lambda: pilot.status()["state"] == "landed", 60, "landed")
        stream.close()
    (flight,) = sorted((tmp_path / "logs").glob("*-flight.mcap"))
    fox = _foxglove(flight)
    frames = fox["/camera/front foxglove.CompressedImage"]
    assert 10 < len(frames) and fox["/camera/front/detections foxglove.ImageAnnotations"]
    with open(flight, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = {ch.topic: ch.message_encoding for ch in summary.channels.values()}
    assert topics["/camera/front"] == "protobuf" and "/camera/front/frame" not in topics  # (never base64 JSON)
    assert topics["/camera/front/detections"] == "protobuf" and topics["/tracking/detections"] == "json"
    with open(flight, "rb") as f:
        decoded = make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/camera/front"])
        image = next(m for _, _, _, m in decoded)
    pixels = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert image.format == "jpeg" and pixels is not None and pixels.shape == (324, 324)
    report = flight_report(flight)
    assert "<h2>Tracking</h2>" in report and "CDF of the lateral error" in report
    assert "paper: 90 % within 12.5 %" in report
