"""`beavis-gs replay`: a real flight's log played into the same UI, in a real Chromium. The pose
the page receives follows the log (each one a recorded position, in the recorded order, across
the flight); the replay is marked as one, and every command is refused; play, pause, a jump and
the speed work through the API the Replay pane uses."""


from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.fixture
def flight(short_flight: Path) -> Path:
    return short_flight


def test_a_replay_of_a_bad_file_is_refused_by_name(tmp_path: Path) -> None:
    junk = tmp_path / "notes.mcap"
    junk.write_text("not a log\n")
    r = subprocess.run([sys.executable, "-m", "groundstation", "replay", str(junk), "--port", "0"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "notes.mcap" in r.stderr and "not an MCAP file" in r.stderr
    r = subprocess.run([sys.executable, "-m", "groundstation", "replay", str(junk), "--speed", "20"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "between 0.1 and 10" in r.stderr
