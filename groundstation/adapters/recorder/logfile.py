"""One MCAP log file being written: JSON messages under JSON Schemas generated from the message
classes (the messages stay the one source of truth), log time on the wall clock carried forward
by the monotonic clock (real dates in Foxglove, never a step backwards), and a chunk closed and
handed to the OS twice a second, so that a killed station loses less than the last second.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from protocols.messages import Message, encode_json, json_schema

PROFILE = ""  # (no registered MCAP profile fits JSON messages of our own)
LIBRARY = "beavis-gs"
CHUNK_S = 0.5  # a chunk's age before it is closed: with the bridge's and the queue's delays, well inside 1 s
CHUNK_BYTES = 1024 * 1024  # whichever comes first


class LogClock:
    """Wall-clock nanoseconds for a monotonic `t_ns`: the wall clock read once, at the start,
    then carried by the monotonic clock (an NTP step later never moves a log backwards)."""

    def __init__(self) -> None:
        self.wall0_ns, self.mono0_ns = time.time_ns(), time.monotonic_ns()

    def wall_ns(self, t_ns: int) -> int:
        return self.wall0_ns + (t_ns - self.mono0_ns)


def unused_path(log_dir: Path, stem: str) -> Path:
    """`stem`.mcap in log_dir, or with -1, -2 ... after it: an earlier log is never overwritten."""
    path, n = log_dir / f"{stem}.mcap", 1
    while path.exists():
        path, n = log_dir / f"{stem}-{n}.mcap", n + 1
    return path


class LogFile:
    """An MCAP file open for writing (created exclusively: it never replaces one)."""

    def __init__(self, path: Path, clock: LogClock, metadata: dict[str, dict[str, str]] | None = None) -> None:
        self.path = path
        self.clock = clock
        self._file = open(path, "xb")
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        for name, data in (metadata or {}).items():
            self._writer.add_metadata(name, data)
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._chunk_opened: float | None = None  # monotonic s of the open chunk's first message
        self.messages = 0

    def add(self, topic: str, msg: Message) -> int:
        """One of our messages, as JSON; returns its log time."""
        ch = self._channels.get(topic)
        if ch is None:
            cls = type(msg)
            schema = self._writer.register_schema(f"beavis.{cls.__name__}", "jsonschema",
                                                  json.dumps(json_schema(cls)).encode())
            ch = self._channels[topic] = self._writer.register_channel(topic, "json", schema)
        log_time = self.clock.wall_ns(msg.t_ns)
        self._put(topic, ch, log_time, encode_json(msg))
        return log_time

    def add_foxglove(self, topic: str, msg: Any, log_time: int) -> None:
        """One of foxglove-sdk's typed messages, protobuf-encoded under its well-known schema. (Any:
        the SDK's message classes share no base class its stubs declare.)"""
        ch = self._channels.get(topic)
        if ch is None:
            s = msg.get_schema()
            schema = self._writer.register_schema(s.name, s.encoding, s.data)
            ch = self._channels[topic] = self._writer.register_channel(topic, "protobuf", schema)
        self._put(topic, ch, log_time, msg.encode())

    def _put(self, topic: str, channel: int, log_time: int, data: bytes) -> None:
        seq = self._sequence[topic] = self._sequence.get(topic, 0) + 1
        self._writer.add_message(channel, log_time=log_time, publish_time=log_time, sequence=seq, data=data)
        self.messages += 1
        if self._chunk_opened is None:
            self._chunk_opened = time.monotonic()

    def tick(self) -> None:
        """Close the open chunk once it is CHUNK_S old, and hand the file's bytes to the OS."""
        if self._chunk_opened is not None and time.monotonic() - self._chunk_opened >= CHUNK_S:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand its bytes to the OS (mcap's Writer closes chunks by size
        only; crash safety needs one every CHUNK_S)."""
        self._writer.flush()
        self._chunk_opened = None

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def close(self) -> None:
        """The summary, the indexes and the footer."""
        self._writer.finish()
        self._file.close()
