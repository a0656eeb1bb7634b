"""A log's own messages read back, CRCs checked: for the recorder's tests in either tier."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mcap.reader import make_reader


def json_messages(path: Path) -> list[tuple[str, dict[str, Any], int]]:
    """(topic, message, log time) of every JSON message in the file (ours; the Foxglove views are
    protobuf), in the file's order."""
    with open(path, "rb") as f:
        return [(ch.topic, json.loads(m.data), m.log_time)
                for _, ch, m in make_reader(f, validate_crcs=True).iter_messages(log_time_order=False)
                if ch.message_encoding == "json"]
