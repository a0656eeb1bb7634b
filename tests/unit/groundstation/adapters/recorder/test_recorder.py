"""The flight recorder: a file per flight, wall-clock log times, chunks closed each second, the
recovery of a killed station's files, and a full disk that stops the recording, not the flight."""


from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader

from groundstation.adapters.recorder import Recorder
from groundstation.core.bus import Bus
from tests.logs import json_messages


def test_log_lines_are_recorded_and_shown_as_foxglove_logs(tmp_path: Path) -> None:
    import logging

    from mcap_protobuf.decoder import DecoderFactory

    from groundstation.core import log_lines

    bus = Bus()
    rec = Recorder(bus, tmp_path)
    handler = log_lines.install(bus, "api")
    try:
        logging.getLogger("cflib.crazyflie").warning("link quality %d %%", 40)
        logging.getLogger("cflib.crazyflie").info("below a library's WARNING: not kept")
        logging.getLogger("groundstation.test").info("ours, from INFO")
    finally:
        log_lines.uninstall(handler)
    logging.getLogger("groundstation.test").error("after uninstalling: not kept")
    rec.close()
    lines = [(d["level"], d["name"], d["message"], d["process"]) for t, d, _ in json_messages(rec.files[0])
             if t == "/station/log"]
    assert lines == [("WARNING", "cflib.crazyflie", "link quality 40 %", "api"),
                     ("INFO", "groundstation.test", "ours, from INFO", "api")]
    with open(rec.files[0], "rb") as f:
        shown = [(d.level, d.name, d.message) for _s, _c, _m, d in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/log"])]
    assert [(name, message) for _, name, message in shown] == [
        ("api.cflib.crazyflie", "link quality 40 %"), ("api.groundstation.test", "ours, from INFO")]
    assert shown[0][0] == 3  # foxglove.Log's WARNING


def test_front_frames_are_recorded_as_images_at_the_recorded_rate_and_never_as_json(tmp_path: Path) -> None:
    """A raw stream's frames too, as PNG under the one CompressedImage schema; 2 a second kept of 10."""
    import cv2
    import numpy as np
    from mcap_protobuf.decoder import DecoderFactory

    from protocols.messages import FrontFrame

    bus = Bus()
    rec = Recorder(bus, tmp_path, camera_fps=2.0)
    pixels = np.random.default_rng(1).integers(0, 255, (244, 324), np.uint8)
    for k in range(10):  # a second of frames at 10 Hz
        bus.publish(FrontFrame(t_ns=1_000_000_000 + k * 100_000_000, frame_id=k, width=324, height=244,
                               format="raw", data=pixels.tobytes()))
    rec.close()
    assert not [t for t, _, _ in json_messages(rec.files[0]) if t == FrontFrame.TOPIC]
    with open(rec.files[0], "rb") as f:
        images = [m for _s, _c, _m, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=["/camera/front"])]
    assert len(images) == 2 and all(i.format == "png" for i in images)
    decoded = cv2.imdecode(np.frombuffer(images[0].data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert decoded is not None and (decoded == pixels).all()


def test_a_footer_pointing_outside_its_file_is_damage_not_an_os_error(tmp_path: Path) -> None:
    import struct

    from mcap.writer import Writer

    from groundstation.adapters.recorder.check import LogError, verify

    path = tmp_path / "bent.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        channel = w.register_channel("/t", "json", w.register_schema("s", "jsonschema", b"{}"))
        w.add_message(channel, 1, b"{}", 1)
        w.finish()
    data = bytearray(path.read_bytes())
    at = len(data) - 8 - 29 + 9  # the footer's summary start (before its offset start, CRC and the magic)
    data[at:at + 8] = struct.pack("<Q", 2**63 - 5)  # an offset the seek itself refuses (EINVAL)
    path.write_bytes(bytes(data))
    with pytest.raises(LogError, match="outside the file"):
        verify(path)
