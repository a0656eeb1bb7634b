"""The reports' command line: its refusals (a file that is not MCAP, an output that exists, a
campaign report that exists, before the campaign runs), and text from a log escaped in the page,
no report module loading matplotlib until it draws."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from groundstation.core.report_page import table
from groundstation.programs.lockstep.campaign_report import write_campaign_report
from tests.stations import cli


def test_logs_report_refuses_a_file_that_is_not_mcap_and_an_output_that_exists(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("a flight, honestly")
    r = cli("logs", "report", str(text))
    assert r.returncode == 1 and "not an MCAP file" in r.stderr and r.stdout == ""
    assert not (tmp_path / "notes.report.html").exists()  # nothing left behind
    taken = tmp_path / "taken.html"
    taken.write_text("mine")
    r = cli("logs", "report", str(text), "-o", str(taken))
    assert r.returncode == 1 and "exists already" in r.stderr and taken.read_text() == "mine"


def test_campaign_report_refuses_an_existing_file_before_the_campaign_runs(tmp_path: Path) -> None:
    taken = tmp_path / "taken.html"
    mine = b"<p>my own report</p>\n\x00\xff"
    taken.write_bytes(mine)
    r = cli("campaign", "altitude-step", "--n", "4", "--quiet", "--report", str(taken))
    assert r.returncode == 1 and r.stdout == "", r.stderr  # refused: no campaign run, no result printed
    assert f"--report {taken} exists already" in r.stderr, r.stderr
    assert taken.read_bytes() == mine  # byte for byte
    with pytest.raises(FileExistsError):  # a file appearing while the campaign runs is not replaced either
        write_campaign_report({"campaign": "speed", "n": 1}, taken)
    assert taken.read_bytes() == mine
    fresh = tmp_path / "fresh.html"  # written whole beside its name and linked in: no part file left
    write_campaign_report({"campaign": "speed", "n": 1}, fresh)
    assert fresh.read_text().startswith("<!DOCTYPE html>") and sorted(p.name for p in tmp_path.iterdir()) == [
        "fresh.html", "taken.html"]


def test_text_from_a_log_is_escaped_and_no_report_module_loads_matplotlib_until_drawing() -> None:
    assert "&lt;script&gt;" in table(["what"], [["<script>alert(1)</script>"]])
    code = ("import sys, groundstation.programs.cli, groundstation.core.report_page, "
            "groundstation.adapters.recorder.flight_log, groundstation.adapters.recorder.flight_report, "
            "groundstation.programs.lockstep.campaign_report, groundstation.programs.apps.logs, "
            "groundstation.programs.apps.campaign; print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "False"
