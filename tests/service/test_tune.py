"""`beavis-gs tune` (programs/lockstep/tune.py) on a local Ray: a small search writes a parameter
file that `--params` reads back, its provenance the search's curve and the held-out figures
before and after, stdout one JSON object; and every refusal comes before Ray starts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from groundstation.programs.apps.params_file import read_params


def _tune(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    return subprocess.run([sys.executable, "-m", "groundstation", "tune", "--quiet", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd, env=env)


def test_a_small_search_writes_a_parameter_file_checked_on_held_out_seeds(tmp_path: Path) -> None:
    out = _tune("--out", "tuned.json", "--report", "tuned.html", "--trials", "3", "--n", "10", "--held-out-n", "10",
                cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    account = json.loads(out.stdout)  # (nothing of Ray's on stdout)
    params = read_params(tmp_path / "tuned.json")
    assert params.values() == account["values"]
    provenance = json.loads((tmp_path / "tuned.json").read_text())["provenance"]
    assert len(provenance["curve"]) == 3 and provenance["flights_per_trial"] == 20
    for held in ("built_in", "tuned"):
        assert provenance["held_out"][held]["fault_flights"] == 10
    assert provenance["held_out"]["seed"] == 0 and provenance["seed"] == 1000
    finalists = provenance["validation"]["finalists"]  # the search's best three and the built-in set, flown again
    assert len(finalists) == 4 and [f["built_in"] for f in finalists] == [False, False, False, True]
    assert provenance["ray"]["overhead_s"] >= 0.0 and provenance["ray"]["reuse_actors"]
    assert "The search: 3 sets of 20 flights" in (tmp_path / "tuned.html").read_text()


@pytest.mark.parametrize("args, message", [
    (("--out", "taken.json"), "taken.json exists already"),
    (("--out", "missing/tuned.json"), "no such directory"),
    (("--out", "tuned.json", "--seed", "1", "--held-out-seed", "0"), "share draws"),
    (("--out", "tuned.json", "--report", "taken.json"), "taken.json exists already"),
])
def test_a_tuning_run_that_could_not_end_well_is_refused_before_it_starts(
        tmp_path: Path, args: tuple[str, ...], message: str) -> None:
    (tmp_path / "taken.json").write_text("{}")
    out = _tune(*args, cwd=tmp_path)
    assert out.returncode == 1 and out.stdout == "" and message in out.stderr
    assert (tmp_path / "taken.json").read_text() == "{}" and not (tmp_path / "tuned.json").exists()
