"""What a log file holds, checked: every record read with its CRCs, and the summary's message
counts compared with what was read (there is no `mcap doctor` here; this is ours). And the
recovery of a file that was never finished (a killed station): every chunk that reads back whole
is copied into a new, finished file; the original is never touched."""

from __future__ import annotations

import errno
import json
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer
from zstandard import ZstdError

from groundstation.adapters.recorder.logfile import LIBRARY, PROFILE
from groundstation.adapters.recorder.progress import open_log

MAGIC = b"\x89MCAP0\r\n"
# What mcap's readers raise on damage: their own errors, a CRC mismatch (ValueError), a record
# cut short, a chunk that does not decompress.
DAMAGE = (McapError, ValueError, EOFError, zlib.error, ZstdError, IndexError, struct.error)


class LogError(Exception):
    """A file that is not a readable MCAP log, named with what is wrong with it."""


@dataclass
class LogCheck:
    path: Path
    finished: bool  # it has its summary and footer
    messages: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None  # log time of the first and last messages (wall clock)
    end_ns: int | None = None
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)


def _is_mcap(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise LogError(f"{path}: cannot read it: {exc.strerror}") from None
    if head != MAGIC:
        raise LogError(f"{path}: not an MCAP file (it does not start with MCAP's magic bytes)")


def verify(path: Path) -> LogCheck:
    """A finished file, read whole with CRC checks and each JSON message parsed; LogError if
    anything fails or disagrees."""
    _is_mcap(path)
    check = LogCheck(path, finished=True)
    try:
        with open_log(path) as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise LogError(f"{path}: no summary: the file was not finished (try `beavis-gs logs recover`)")
            for _schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.message_encoding == "json":
                    json.loads(message.data)  # (a JSONDecodeError is a ValueError: damage)
                _count(check, channel.topic, message.log_time)
            check.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except DAMAGE as exc:
        raise LogError(f"{path}: damaged: {type(exc).__name__}: {exc}") from None
    except OSError as exc:
        if exc.errno != errno.EINVAL:
            raise
        # (mcap seeks where the file's own footer points: outside the file, the seek itself fails)
        raise LogError(f"{path}: damaged: its footer points outside the file") from None
    counted = {summary.channels[ch].topic: n for ch, n in summary.statistics.channel_message_counts.items()}
    if counted != check.per_topic or summary.statistics.message_count != check.messages:
        raise LogError(f"{path}: its summary counts {summary.statistics.message_count} messages "
                       f"({counted}), its chunks hold {check.messages} ({check.per_topic})")
    return check


def _count(check: LogCheck, topic: str, log_time: int) -> None:
    check.messages += 1
    check.per_topic[topic] = check.per_topic.get(topic, 0) + 1
    check.start_ns = log_time if check.start_ns is None else min(check.start_ns, log_time)
    check.end_ns = log_time if check.end_ns is None else max(check.end_ns, log_time)


def looks_finished(path: Path) -> bool:
    """Whether the file ends as a finished MCAP file does (footer, then the magic): cheap enough
    for every file of a log directory at start; `verify` is the real check."""
    try:
        with open(path, "rb") as f:
            f.seek(0, 2)
            if f.tell() < 2 * len(MAGIC):
                return False
            f.seek(-len(MAGIC), 2)
            return f.read() == MAGIC
    except OSError:
        return False


def recovered_name(path: Path) -> Path:
    return path.with_name(path.name.removesuffix(".mcap") + ".recovered.mcap")


def recover(src: Path, out: Path | None = None) -> tuple[Path, LogCheck]:
    """Copy what `src` holds up to its first damaged or missing record into a new finished file
    (`out`, by default `*.recovered.mcap` beside it, which must not exist). Returns its check."""
    _is_mcap(src)
    out = out or recovered_name(src)
    if out.exists():
        raise LogError(f"{out} exists already: name another output (-o), nothing was overwritten")
    if out.resolve() == src.resolve():
        raise LogError("the recovered file cannot replace the original")
    with open_log(src) as f, open(out, "xb") as g:
        writer = Writer(g, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library=LIBRARY)
        _copy_whole_chunks(f, writer)
        writer.finish()
    return out, verify(out)


def _copy_whole_chunks(f: Any, writer: Writer) -> None:
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}

    def take(record: Any) -> None:
        if isinstance(record, Schema) and record.id not in schemas:
            schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel) and record.id not in channels:
            channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                          schemas.get(record.schema_id, 0), dict(record.metadata))
        elif isinstance(record, Message) and record.channel_id in channels:
            writer.add_message(channels[record.channel_id], record.log_time, record.data, record.publish_time,
                               record.sequence)
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))

    try:
        for record in StreamReader(f, emit_chunks=True, validate_crcs=True).records:
            if isinstance(record, Footer):
                return
            if isinstance(record, Chunk):
                inner = list(breakup_chunk(record, validate_crc=True))  # whole, or not at all
                for r in inner:
                    take(r)
            else:
                take(record)
    except DAMAGE:
        return  # the end of what was written whole: the open chunk of the killed writer, or damage
