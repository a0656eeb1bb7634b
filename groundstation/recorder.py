"""The flight recorder: every bus topic into one MCAP file (JSON messages, JSON Schemas generated
from the message classes), written by its own thread from a bounded queue so that a slow disk
never reaches the control loop. The recorder issue extends it (Foxglove schemas, crash safety,
export, replay); the file format stays.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from pathlib import Path
from typing import Any

from mcap.writer import Writer

from groundstation.bus import Bus
from protocols.messages import json_schema, to_jsonable


class Recorder:
    def __init__(self, bus: Bus, log_dir: str | Path, depth: int = 100_000) -> None:
        self.bus = bus
        self.dir = Path(log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = self.dir / f"beavis-{stamp}.mcap"
        n = 1
        while path.exists():  # never overwrite an earlier log
            path, n = self.dir / f"beavis-{stamp}-{n}.mcap", n + 1
        self.path = path
        self._file = open(path, "xb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="beavis-gs")
        self._channels: dict[str, int] = {}
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self.dropped = 0
        self.written = 0
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()
        bus.on_every(self._offer)

    def _offer(self, topic: str, msg: Any) -> None:
        try:
            self._queue.put_nowait((topic, msg, time.time_ns()))
        except queue.Full:
            self.dropped += 1

    def _channel(self, topic: str, msg: Any) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            cls = type(msg)
            schema = self._writer.register_schema(
                f"beavis.{cls.__name__}", "jsonschema", json.dumps(json_schema(cls)).encode()
            )
            ch = self._channels[topic] = self._writer.register_channel(topic, "json", schema)
        return ch

    def _run(self) -> None:
        seq: dict[str, int] = {}
        while True:
            item = self._queue.get()
            if item is None:
                return
            topic, msg, wall_ns = item
            ch = self._channel(topic, msg)
            seq[topic] = seq.get(topic, 0) + 1
            self._writer.add_message(
                ch,
                log_time=wall_ns,
                publish_time=wall_ns,
                sequence=seq[topic],
                data=json.dumps(to_jsonable(msg)).encode(),
            )
            self.written += 1

    def close(self) -> None:
        """Drain the queue and finish the file (summary, index and footer)."""
        self.bus.off_every(self._offer)
        self._queue.put(None)
        self._thread.join(timeout=10.0)
        self._writer.finish()
        self._file.close()
