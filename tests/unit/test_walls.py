"""The architecture's walls (docs/ARCHITECTURE.md): imports that must never exist, the libraries the
pure layers must not load, no module pair that imports each other, and functions a reader can
take in at once."""


from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


PACKAGES = ("groundstation", "protocols", "firmware_bridge")


MAX_CLASS_LINES = 250  # (a class past this does several jobs: split it by job)
MAX_FUNCTION_LINES = 60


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


def top_level(package: str) -> dict[str, set[str]]:
    return {str(p.relative_to(ROOT)): {n.split(".")[0] for n in _imports(p)} for p in (ROOT / package).rglob("*.py")}


def test_protocols_imports_nothing_of_ours() -> None:
    for path, names in top_level("protocols").items():
        assert not names & {"groundstation", "firmware_bridge", "web"}, path


def test_flight_core_imports_no_plant_and_no_io() -> None:
    banned = {"firmware_bridge", "cflib", "fastapi", "viser", "mcap", "serial", "socket", "asyncio"}
    for path, names in top_level("groundstation/core/flight").items():
        assert not names & banned, (path, names & banned)


def test_the_core_opens_no_door_and_starts_no_process() -> None:
    banned = {"firmware_bridge", "cflib", "fastapi", "starlette", "uvicorn", "viser", "mcap", "serial", "httpx",
              "socket", "subprocess", "multiprocessing"}
    for path, names in top_level("groundstation/core").items():
        assert not names & banned, (path, names & banned)


def test_the_vehicle_does_not_know_its_station() -> None:
    for path, names in top_level("firmware_bridge").items():
        assert "groundstation" not in names, path


def test_only_the_simulation_the_benchmarks_and_the_sitl_delegation_import_the_vehicle() -> None:
    allowed = ("groundstation.programs.lockstep", "groundstation.programs.bench", "groundstation.programs.cli")
    for module, names in _ours().items():
        if module.startswith("groundstation") and any(n.startswith("firmware_bridge") for n in names):
            assert module.startswith(allowed), module


def test_only_the_link_imports_cflib() -> None:
    for path, names in top_level("groundstation").items():
        if "cflib" in names:
            assert path.startswith("groundstation/adapters/link/"), path


def test_no_two_modules_import_each_other() -> None:
    graph = _ours()
    pairs = sorted((a, b) for a, deps in graph.items() for b in deps if a < b and a in graph.get(b, set()))
    assert pairs == []


Named = ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef


def _longer_than(kinds: type[Named] | tuple[type[Named], ...], most: int) -> list[str]:
    long = []
    for pkg in ("groundstation", "firmware_bridge", "protocols"):
        for path in (ROOT / pkg).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, Named) and isinstance(node, kinds) and node.end_lineno is not None:
                    lines = node.end_lineno - node.lineno + 1
                    if lines > most:
                        long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({lines} lines)")
    return long


def test_no_state_is_compared_as_a_string_and_no_log_field_read_by_name() -> None:
    """States are the enums of protocols/states.py and a flight log's messages are typed
    (`FlightLog.of`), so neither a `state == "..."` nor a `.col(topic, "field")` has a place."""
    found = [f"{p.relative_to(ROOT)}:{n}" for p in (ROOT / "groundstation").rglob("*.py")
             for n, line in enumerate(p.read_text().splitlines(), 1) if re.search(r'state == "|\.col\(', line)]
    assert found == []


def test_no_function_is_longer_than_a_screen() -> None:
    assert _longer_than((ast.FunctionDef, ast.AsyncFunctionDef), MAX_FUNCTION_LINES) == []


def test_no_class_is_past_its_size() -> None:
    assert _longer_than(ast.ClassDef, MAX_CLASS_LINES) == []


def _layers() -> list[str]:
    """The rooms of docs/ARCHITECTURE.md's table of layers, top to bottom."""
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text().split("## The layers of `groundstation/`", 1)[1]
    table = text.split("| room |", 1)[1].split("\n\n", 1)[0]
    return [line.split("`")[1] for line in table.splitlines() if line.startswith("| `")]


LAYERS = ("core", "adapters", "service", "programs")  # the folders of groundstation/, top-down


def _room(module: str, rooms: list[str]) -> str | None:
    """The room of a module of groundstation, `layer/room/` or `layer/module.py` (None for the
    package, its `__main__` and a layer's own package)."""
    parts = module.split(".")
    if len(parts) <= 2:
        return None
    here = "/".join(parts[1:3])
    found = [r for r in rooms if r in (here + "/", here + ".py")]
    assert found, f"{module} is in no row of docs/ARCHITECTURE.md's table of layers"
    return found[0]


def test_the_tree_shows_the_layers_in_order_with_nothing_loose_beside_them() -> None:
    rooms = _layers()
    layers = [r.split("/")[0] for r in rooms]
    assert sorted(set(layers), key=layers.index) == list(LAYERS), layers  # (each layer's rooms together, in order)
    assert all(layers.index(a) <= layers.index(b) for a, b in zip(layers, layers[1:], strict=False)), layers
    top = {p.name for p in (ROOT / "groundstation").iterdir() if p.name != "__pycache__"}
    assert top == {*LAYERS, "__init__.py", "__main__.py"}, top - {*LAYERS, "__init__.py", "__main__.py"}
    for layer in LAYERS:
        inside = {p.name for p in (ROOT / "groundstation" / layer).iterdir()} - {"__init__.py", "__pycache__"}
        assert {f"{layer}/{n}" + ("/" if (ROOT / "groundstation" / layer / n).is_dir() else "") for n in inside} \
            == {r for r in rooms if r.startswith(layer + "/")}, layer


def test_every_module_imports_only_its_room_and_the_rooms_above_it() -> None:
    rooms = _layers()
    assert rooms[-1] == "programs/cli.py" and len(rooms) == len(set(rooms)), rooms
    wrong = []
    for module, deps in _ours().items():
        if not module.startswith("groundstation."):
            continue
        mine = _room(module, rooms)
        for dep in deps:
            theirs = _room(dep, rooms) if dep.startswith("groundstation.") else None
            if mine and theirs and rooms.index(theirs) > rooms.index(mine):
                wrong.append(f"{module} ({mine}) imports {dep} ({theirs}, below it)")
    assert wrong == []


def _may_import() -> dict[str, set[str]]:
    """Each room's "may import" column of docs/ARCHITECTURE.md's table, as names of our rooms and
    modules (`session`, `api.station`, `thermal`; the libraries, and what a parenthesis says, left out)."""
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text().split("## The layers of `groundstation/`", 1)[1]
    table = text.split("| room |", 1)[1].split("\n\n", 1)[0]
    out: dict[str, set[str]] = {}
    for line in table.splitlines():
        if line.startswith("| `"):
            room, column = line.split("`")[1], line.rsplit("|", 2)[1]
            names = {re.sub(r"\(.*?\)", "", n).strip().removesuffix(".py") for n in column.split(",")}
            out[room] = {n for n in names if n}
    return out


def test_every_room_imports_only_what_its_row_says_it_may() -> None:
    rooms, allowed = _layers(), _may_import()
    wrong = set()
    for module, deps in _ours().items():
        mine = _room(module, rooms) if module.startswith("groundstation.") else None
        if mine is None or "everything" in " ".join(allowed[mine]):
            continue
        for dep in deps:
            theirs = _room(dep, rooms) if dep.startswith("groundstation.") else None
            if theirs is None or theirs == mine:
                continue
            path = dep.split(".", 2)[2]  # (without the package and its layer, as the column names it)
            if not any(path == a or path.startswith(a + ".") for a in allowed[mine]):
                wrong.add(f"{mine} imports {path}: its row does not say it may")
    assert sorted(wrong) == []
