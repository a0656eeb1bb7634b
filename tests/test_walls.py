"""The architecture's walls: imports that must never exist."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def imports(package: str) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for path in (ROOT / package).rglob("*.py"):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
        found[str(path.relative_to(ROOT))] = names
    return found


def test_protocols_imports_nothing_of_ours() -> None:
    for path, names in imports("protocols").items():
        assert not names & {"groundstation", "firmware_bridge", "web"}, path


def test_flight_core_imports_no_plant_and_no_io() -> None:
    banned = {"firmware_bridge", "cflib", "fastapi", "viser", "mcap", "serial", "socket", "asyncio"}
    for path, names in imports("groundstation/flight").items():
        assert not names & banned, (path, names & banned)


def test_the_vehicle_does_not_know_its_station() -> None:
    for path, names in imports("firmware_bridge").items():
        assert "groundstation" not in names, path
