"""The interfaces users and scripts rely on may gain, never lose: the REST API's schema against the
one recorded when this test was written (tests/data/openapi-v1.json). A path, operation,
parameter, field, type or required field that disappears or changes fails here; additions pass.
When the API grows, nothing here needs changing; refresh the file only to accept an addition as
the new floor."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from groundstation.core.config import ServeSettings, SessionConfig
from groundstation.programs.apps.service import create_app

RECORDED = Path(__file__).resolve().parents[4] / "data" / "openapi-v1.json"


def refs(node: Any) -> set[str]:
    """The component schemas `node` refers to, directly."""
    if isinstance(node, dict):
        own = {node["$ref"].rsplit("/", 1)[1]} if isinstance(node.get("$ref"), str) else set()
        return own.union(*(refs(v) for v in node.values()))
    return set().union(*(refs(v) for v in node)) if isinstance(node, list) else set()


def request_schemas(spec: dict[str, Any]) -> set[str]:
    """Every component schema a client sends (a request body, and what those refer to)."""
    schemas = spec["components"]["schemas"]
    todo = refs([op.get("requestBody", {}) for item in spec["paths"].values() for op in item.values()])
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        seen.add(name)
        todo |= refs(schemas[name]) - seen
    return seen


def losses(before: Any, after: Any, path: str = "", sent: frozenset[str] = frozenset()) -> list[str]:
    """Everything of `before` that `after` no longer has: dict keys recursively, parameters by
    name, any other value equal but the prose (`description`); a response's required fields may grow
    (the server promises more), a request's (the `sent` schemas) may not (a client that worked would
    be refused)."""
    if isinstance(before, dict):
        if not isinstance(after, dict):
            return [f"{path}: no longer an object"]
        return [loss for k, v in before.items() if k != "description"
                for loss in ([f"{path}.{k}: removed"] if k not in after else losses(v, after[k], f"{path}.{k}", sent))]
    if isinstance(before, list) and path.endswith(".parameters"):
        return losses({p["name"]: p for p in before}, {p["name"]: p for p in after}, path, sent)
    if isinstance(before, list) and path.endswith(".required") and path.split(".")[-2] not in sent:
        gone = set(before) - set(after)
        return [f"{path}: {sorted(gone)} no longer required"] if gone else []
    return [] if before == after else [f"{path}: {json.dumps(before)[:120]} -> {json.dumps(after)[:120]}"]


def test_the_api_schema_only_grows(tmp_path: Path) -> None:
    before = json.loads(RECORDED.read_text())
    now = create_app(ServeSettings(session=SessionConfig(), data_dir=tmp_path)).openapi()
    assert losses(before, now, sent=frozenset(request_schemas(now))) == []


def test_the_check_catches_a_loss() -> None:
    before: dict[str, Any] = {"paths": {"/a": {"get": {"parameters": [{"name": "x", "in": "query"}]}}},
              "schemas": {"M": {"required": ["a", "b"], "properties": {"a": {"type": "integer"}}}}}
    after = {
        "paths": {"/a": {"get": {"parameters": []}}},
        "schemas": {"M": {"required": ["a"], "properties": {"a": {"type": "string"}}}},
    }
    assert len(losses(before, after)) == 3
    assert losses(before, before) == [] and losses(before, {**before, "extra": 1}) == []
    grown = {**before, "schemas": {"M": {**before["schemas"]["M"], "required": ["a", "b", "c"]}}}
    assert losses(before, grown) == [] and len(losses(before, grown, sent=frozenset({"M"}))) == 1
