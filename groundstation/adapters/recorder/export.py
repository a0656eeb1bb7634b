"""A part of a log for taking away: a time range and a set of topics, as a new MCAP file (every
record as it was written, Foxglove's views included, with the source's metadata) or as CSV (one
file a topic, nested fields flattened, each header with its unit; zipped when there are more
than one). For a spreadsheet, a script or a colleague without Foxglove.

The source is always a log of the log directory named as `logs list` names it (`library.log_in`), so no
name given to the CLI or to the API reaches a file outside it. Whatever is wrong with a request
(an unknown topic, a range that holds nothing, a damaged file) is a LogError saying so, raised
before anything is written."""

from __future__ import annotations

import csv
import io
import json
import re
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from groundstation.adapters.recorder.check import LogCheck, LogError, verify
from groundstation.adapters.recorder.logfile import LIBRARY, PROFILE
from groundstation.adapters.recorder.progress import open_log
from protocols.json_types import JsonObject
from protocols.messages import TOPICS, unit_of

FORMATS = ("mcap", "csv")


@dataclass(frozen=True)
class Selection:
    """What to take: topics (None: all) and a range in seconds from the log's first message."""

    topics: tuple[str, ...] | None = None
    start_s: float | None = None
    end_s: float | None = None


@dataclass(frozen=True)
class Plan:
    """A selection checked against a log: the topics it names and the log-time range, inclusive."""

    source: Path
    check: LogCheck
    fmt: str  # "mcap" or "csv"
    topics: tuple[str, ...]
    log_start_ns: int  # the log's first message: where the seconds count from
    start_ns: int
    end_ns: int
    start_s: float  # the same range, in seconds from the log's first message
    end_s: float
    whole: bool  # no range was asked for

    def read(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """The selected messages in log-time order. Read chunk by chunk with their CRCs, never
        through the message indexes, which carry no CRC: a damaged index must not pass for data."""
        with open_log(self.source) as f:
            found = list(make_reader(f, validate_crcs=True).iter_messages(
                topics=list(self.topics), starting_at=self.start_ns, ending_at=self.end_ns, log_time_order=False))
        found.sort(key=lambda item: item[2].log_time)
        yield from found


def _encodings(source: Path) -> dict[str, str]:
    with open_log(source) as f:
        summary = make_reader(f).get_summary()
    return {c.topic: c.message_encoding for c in summary.channels.values()} if summary else {}


def plan(source: Path, sel: Selection, fmt: str = "mcap") -> Plan:
    """`sel` checked against the log (read whole with its CRCs first) for an export to `fmt`:
    LogError naming the problem. CSV takes our JSON topics (Foxglove's views are not tables)."""
    if fmt not in FORMATS:
        raise LogError(f"no export format {fmt!r}: {' or '.join(FORMATS)}")
    check = verify(source)
    if check.start_ns is None or check.end_ns is None:
        raise LogError(f"{source.name}: the log holds no messages")
    encodings = _encodings(source)
    known = {t for t in check.per_topic if fmt == "mcap" or encodings.get(t) == "json"}
    if sel.topics is not None and not sel.topics:
        raise LogError("no topics named")
    unknown = [t for t in sel.topics or () if t not in known]
    if unknown:
        views = [t for t in unknown if t in check.per_topic]
        why = f" ({', '.join(views)}: Foxglove's protobuf views, exported to MCAP only)" if views else ""
        raise LogError(f"{source.name} has no topic {', '.join(map(repr, unknown))} to export as {fmt}{why}; "
                       f"it has: {', '.join(sorted(known))}")
    span_s = (check.end_ns - check.start_ns) / 1e9
    start_s = 0.0 if sel.start_s is None else sel.start_s
    end_s = span_s if sel.end_s is None else sel.end_s
    if start_s > span_s:
        raise LogError(f"the range starts at {start_s:g} s, after the log ends (it spans 0 to {span_s:.3f} s)")
    if start_s < 0 or end_s < start_s:
        raise LogError(f"the range {start_s:g} to {end_s:g} s is backwards (the log spans 0 to {span_s:.3f} s)")
    topics = tuple(sel.topics) if sel.topics else tuple(sorted(known))
    t0 = check.start_ns
    p = Plan(source, check, fmt, topics, t0, t0 + round(start_s * 1e9), t0 + round(end_s * 1e9), start_s, end_s,
             whole=sel.start_s is None and sel.end_s is None)
    if not any(True for _ in p.read()):
        raise LogError(f"the range {start_s:g} to {end_s:g} s holds no messages of {', '.join(topics)} "
                       f"(the log spans 0 to {span_s:.3f} s)")
    return p


def write_mcap(p: Plan, out: IO[bytes]) -> None:
    """The selection as an MCAP file: each message's bytes, schema and channel as they were."""
    w = Writer(out, compression=CompressionType.ZSTD)
    w.start(profile=PROFILE, library=LIBRARY)
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    for schema, channel, message in p.read():
        if channel.id not in channels:
            sid = 0
            if schema is not None:
                if schema.id not in schemas:
                    schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                sid = schemas[schema.id]
            channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding, sid,
                                                      dict(channel.metadata))
        w.add_message(channels[channel.id], message.log_time, message.data, message.publish_time, message.sequence)
    for name, data in p.check.metadata.items():
        w.add_metadata(name, data)
    w.add_metadata("export", {"source": p.source.name, "topics": ",".join(p.topics),
                              "start_ns": str(p.start_ns), "end_ns": str(p.end_ns)})
    w.finish()


def flatten(value: Any, prefix: str, out: JsonObject) -> None:
    """A JSON value as flat columns: `a.b` for an object's fields, `a[0]` for an array's items."""
    if isinstance(value, dict):
        for k, v in value.items():
            flatten(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            flatten(v, f"{prefix}[{i}]", out)
    else:
        out[prefix] = value


def header(topic: str, column: str) -> str:
    """A column's header with its unit in brackets, as the message class defines it."""
    cls = TOPICS.get(topic)
    unit = unit_of(cls, re.split(r"[.\[]", column, maxsplit=1)[0]) if cls is not None else None
    return f"{column} [{unit}]" if unit else column


def csv_name(topic: str) -> str:
    """A topic's CSV file name: `/flight/state` -> `flight_state.csv` (never a path)."""
    return (re.sub(r"[^A-Za-z0-9]+", "_", topic).strip("_") or "topic") + ".csv"


def _tables(p: Plan) -> dict[str, tuple[dict[str, None], list[JsonObject]]]:
    """Per topic: its columns in first-seen order (a dict as an ordered set) and its rows."""
    tables: dict[str, tuple[dict[str, None], list[JsonObject]]] = {}
    for _schema, channel, message in p.read():
        row: JsonObject = {"log_time_ns": message.log_time, "time_s": (message.log_time - p.log_start_ns) / 1e9}
        flatten(json.loads(message.data), "", row)
        columns, rows = tables.setdefault(channel.topic, ({}, []))
        columns.update(dict.fromkeys(row))
        rows.append(row)
    return tables


def _cell(v: Any) -> Any:
    """JSON's spelling for what CSV has none of: an empty cell for null, true and false."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    return v


def _csv_text(topic: str, columns: dict[str, None], rows: list[JsonObject]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([header(topic, c) if c != "time_s" else "time_s [s]" for c in columns])
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def write_csv(p: Plan, out: IO[bytes]) -> None:
    """The selection as CSV: one topic, one CSV file; several, a zip of one each."""
    tables = _tables(p)
    if len(p.topics) == 1:
        ((topic, (columns, rows)),) = tables.items()
        out.write(_csv_text(topic, columns, rows).encode())
        return
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for topic, (columns, rows) in tables.items():
            z.writestr(csv_name(topic), _csv_text(topic, columns, rows))


def suffix(p: Plan) -> str:
    """The export's file name extension: .mcap, .csv, or .zip for several topics as CSV."""
    if p.fmt == "mcap":
        return ".mcap"
    return ".csv" if len(p.topics) == 1 else ".zip"


def export(p: Plan, out: IO[bytes]) -> None:
    (write_mcap if p.fmt == "mcap" else write_csv)(p, out)


def default_name(p: Plan) -> str:
    """`<log>.export[-<start>-<end>s][-<topic>].<ext>`: what was taken, readable in the name."""
    stem = p.source.name.removesuffix(".mcap") + ".export"
    if not p.whole:
        stem += f"-{p.start_s:g}-{p.end_s:g}s"
    if len(p.topics) == 1:
        stem += "-" + csv_name(p.topics[0]).removesuffix(".csv")
    return stem + suffix(p)
