"""The suite's three tiers, one directory each: `tests/unit` (in-process, no sockets,
subprocesses or sleeps: `make fast`), `tests/service` (the real link, `serve`, subprocesses and
flights in real time) and `tests/browser` (Chromium, one at a time). Each test is marked with its
tier's name, so `-m unit` and the like select by tier too."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

TIERS = ("unit", "service", "browser")
HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        tier = item.path.resolve().relative_to(HERE).parts[0]
        if tier in TIERS:
            item.add_marker(tier)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
