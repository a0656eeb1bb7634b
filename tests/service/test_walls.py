"""A wall of docs/ARCHITECTURE.md checked in fresh interpreters: the libraries the pure layers
must not load (the other walls, read from the source, are the unit tier's test_walls)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.unit.test_walls import ROOT, _ours


@pytest.mark.parametrize("package", ["groundstation.core.flight", "groundstation.core.mission",
                                     "groundstation.programs.lockstep"])
def test_the_pure_layers_load_no_link_web_or_log_library(package: str) -> None:
    """Checked in a fresh interpreter, through what importing the package and all its modules
    actually loads (an import hidden in a chain shows here, not in the source)."""
    modules = sorted(m for m in _ours() if m == package or m.startswith(package + "."))
    code = ("import importlib, json, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            "print(json.dumps(sorted({n.split('.')[0] for n in sys.modules})))")
    loaded = set(json.loads(subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                                           check=True, timeout=120).stdout))
    assert not loaded & {"cflib", "fastapi", "uvicorn", "viser", "mcap", "starlette"}, sorted(
        loaded & {"cflib", "fastapi", "uvicorn", "viser", "mcap"}
    )


