"""JSON as the station writes it out (campaign and benchmark results, exports, summaries) and reads
it in (a mission's metadata): the one place `Any` stands for a JSON value, since Python's types
cannot spell a JSON value recursively without losing what mypy can check of the rest."""

from typing import Any

JsonObject = dict[str, Any]  # a JSON object
