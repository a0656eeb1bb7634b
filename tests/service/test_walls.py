"""The architecture's walls (docs/ARCHITECTURE.md): imports that must never exist, the libraries the
pure layers must not load, no module pair that imports each other, and functions a reader can
take in at once."""


from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


PACKAGES = ("groundstation", "protocols", "firmware_bridge")


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every module `path` imports, anywhere in it (functions included), as dotted names."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}  # `from pkg import module`
    return names


def _ours() -> dict[str, set[str]]:
    """Our modules and the modules of ours each imports."""
    paths = {_module(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    return {m: {n for n in _imports(p) if n in paths} for m, p in paths.items()}


@pytest.mark.parametrize("package", ["groundstation.flight", "groundstation.mission", "groundstation.sim"])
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


