"""`bench recorder`: how fast the recorder writes the station's real topic mix, against a plain
`mcap` Writer given the same messages as JSON in the same run.

The mix is a real flight's (the emulated vehicle through the session, every bus message kept).
Ours is the whole recorder path: the bus, the bounded queue, the writer thread, the split into
files, the Foxglove views, chunks closed twice a second, until its files are finished. The plain
baseline registers one channel a topic and adds each message's JSON (the standard library's
`json.dumps`, as mcap's own examples write it) to one file. A second baseline is the same plain
Writer given our encoder's bytes (msgspec), so that the recorder's own cost shows apart from the
encoder's. The third, which `met` is judged against, writes the very bytes our files hold: our
JSON and the Foxglove views (made and encoded as the recorder makes them) into one plain file, so
that what is left is the recorder's own machinery (the bus, the queue and its thread, the files
split by flight, chunks closed twice a second). They take turns over several rounds; each figure
is the median."""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from groundstation.adapters.recorder import Recorder
from groundstation.adapters.recorder.foxglove import FoxgloveView
from groundstation.adapters.recorder.logfile import LogClock
from groundstation.core.bus import Bus
from protocols.json_types import JsonObject
from protocols.messages import encode_json, json_schema, to_jsonable

TARGET_RATIO = 1.5
MISSION = {"geofence": {"min": [-2.0, -2.0, 0.0], "max": [2.0, 2.0, 2.5]}, "recovery": [0.0, 0.0, 1.0],
           "waypoints": [{"x": 0.6, "y": 0.0, "z": 1.0, "hold_s": 1.0, "speed_mps": 0.4},
                         {"x": 0.0, "y": 0.5, "z": 1.2, "hold_s": 1.0, "speed_mps": 0.4}]}


def flight_mix(work: Path) -> list[tuple[str, Any]]:
    """Every message a short real flight published, in order."""
    from groundstation.core.config import SessionConfig
    from groundstation.programs.apps.fly import fly

    path = work / "mission.json"
    path.write_text(json.dumps(MISSION))
    bus = Bus()
    mix: list[tuple[str, Any]] = []
    bus.on_every(lambda topic, msg: mix.append((topic, msg)))
    fly(str(path), SessionConfig(log_dir=None), bus=bus)
    return mix


def _ours(mix: list[tuple[str, Any]], out: Path) -> tuple[float, int]:
    bus = Bus()
    t0 = time.perf_counter()
    rec = Recorder(bus, out, depth=len(mix) + 1)
    for _topic, msg in mix:
        bus.publish(msg)
    rec.close()
    elapsed = time.perf_counter() - t0
    if rec.dropped or rec.error:
        raise SystemExit(f"beavis-gs: bench recorder: the recorder dropped {rec.dropped} ({rec.error})")
    return elapsed, sum(p.stat().st_size for p in rec.files)


def _stdlib_json(msg: Any) -> bytes:
    return json.dumps(to_jsonable(msg)).encode()


def _plain(mix: list[tuple[str, Any]], out: Path, encode: Callable[[Any], bytes]) -> float:
    t0 = time.perf_counter()
    with open(out, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start()
        channels: dict[str, int] = {}
        for topic, msg in mix:
            ch = channels.get(topic)
            if ch is None:
                cls = type(msg)
                schema = w.register_schema(cls.__name__, "jsonschema", json.dumps(json_schema(cls)).encode())
                ch = channels[topic] = w.register_channel(topic, "json", schema)
            w.add_message(ch, log_time=msg.t_ns, publish_time=msg.t_ns, data=encode(msg))
        w.finish()
    return time.perf_counter() - t0


def _plain_same_bytes(mix: list[tuple[str, Any]], out: Path) -> float:
    """One plain Writer given everything the recorder writes: our JSON and the Foxglove views."""
    t0 = time.perf_counter()
    view, clock = FoxgloveView(), LogClock()
    with open(out, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start()
        channels: dict[str, int] = {}

        def channel(topic: str, name: str, encoding: str, schema_encoding: str, schema: bytes) -> int:
            if topic not in channels:
                channels[topic] = w.register_channel(topic, encoding, w.register_schema(name, schema_encoding, schema))
            return channels[topic]

        for topic, msg in mix:
            cls = type(msg)
            ch = channels.get(topic) or channel(topic, cls.__name__, "json", "jsonschema",
                                                json.dumps(json_schema(cls)).encode())
            log_time = clock.wall_ns(msg.t_ns)
            w.add_message(ch, log_time=log_time, publish_time=log_time, data=encode_json(msg))
            for ftopic, fmsg in view.convert(msg, log_time):
                s = fmsg.get_schema()
                fch = channels.get(ftopic) or channel(ftopic, s.name, "protobuf", s.encoding, s.data)
                w.add_message(fch, log_time=log_time, publish_time=log_time, data=fmsg.encode())
        w.finish()
    return time.perf_counter() - t0


def bench_recorder(rounds: int = 5) -> JsonObject:
    """The figures `bench recorder --json` prints; the mix is flown once, then written by each."""
    with tempfile.TemporaryDirectory(prefix="beavis-bench-recorder-") as tmp:
        work = Path(tmp)
        mix = flight_mix(work)
        ours, plain, same, whole, sizes = [], [], [], [], []
        for i in range(rounds):
            (work / f"ours{i}").mkdir()
            elapsed, size = _ours(mix, work / f"ours{i}")
            ours.append(elapsed)
            sizes.append(size)
            plain.append(_plain(mix, work / f"plain{i}.mcap", _stdlib_json))
            same.append(_plain(mix, work / f"same{i}.mcap", encode_json))
            whole.append(_plain_same_bytes(mix, work / f"whole{i}.mcap"))
    t_ours, t_plain, t_same = statistics.median(ours), statistics.median(plain), statistics.median(same)
    ratio = t_ours / statistics.median(whole)
    return {
        "messages": len(mix),
        "topics": len({t for t, _ in mix}),
        "messages_per_s": round(len(mix) / t_ours),
        "mb_per_s": round(statistics.median(sizes) / t_ours / 1e6, 3),
        "plain_messages_per_s": round(len(mix) / t_plain),
        "ratio_vs_plain": round(t_ours / t_plain, 3),
        "plain_same_encoder_messages_per_s": round(len(mix) / t_same),
        "ratio_vs_plain_same_encoder": round(t_ours / t_same, 3),
        "plain_same_bytes_messages_per_s": round(len(mix) / statistics.median(whole)),
        "ratio_vs_plain_same_bytes": round(ratio, 3),
        "target_ratio": TARGET_RATIO,
        "met": ratio <= TARGET_RATIO,  # (against the plain Writer given the same bytes)
        "rounds": rounds,
        "note": "ours: bus -> queue -> writer thread -> files split by flight, with the Foxglove views, "
                "until finished; plain: one mcap Writer, json.dumps of each message, one channel a topic; "
                "plain_same_encoder: that Writer given our msgspec bytes; plain_same_bytes (what `met` is judged "
                "against): that Writer given every byte our files hold, the Foxglove views made as ours makes them",
    }
