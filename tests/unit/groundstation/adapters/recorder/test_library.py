"""The log directory's listing: which logs are flights' (the recorder's names for them, a second's
name taken and a recovered copy included), never a session's ground file."""

from __future__ import annotations

from pathlib import Path

import pytest

from groundstation.adapters.recorder.library import is_flight, listing


@pytest.mark.parametrize(("name", "flight"), [
    ("beavis-20261225-010203-flight.mcap", True),
    ("beavis-20261225-010203-flight-1.mcap", True),  # (a second flight that second: unused_path's -N)
    ("beavis-20261225-010203-flight-1.recovered.mcap", True),
    ("beavis-20261225-010203-ground.mcap", False),
    ("beavis-20261225-010203-ground-2.mcap", False),
    ("beavis-20261225-010203-flightless.mcap", False),
    ("flight.mcap", False),
])
def test_a_flights_log_is_known_by_the_recorders_name_for_it(name: str, flight: bool) -> None:
    assert is_flight(name) is flight


def test_the_listing_says_which_logs_are_flights(tmp_path: Path) -> None:
    for name in ("beavis-1-ground.mcap", "beavis-1-flight.mcap", "beavis-1-flight-1.mcap"):
        (tmp_path / name).write_bytes(b"")
    assert {log.name: log.flight for log in listing(tmp_path)} == {
        "beavis-1-ground.mcap": False, "beavis-1-flight.mcap": True, "beavis-1-flight-1.mcap": True}
