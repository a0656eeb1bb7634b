"""Campaigns: lockstep batch simulations that reproduce the paper's evaluation, one module each,
each returning one JSON-ready dict with the paper's figure beside ours under "paper".

A campaign module's `run(n=, seed=, wind_mps=, engine=)` flies it (its chunks of flights as the
engine's tasks, engine.py) (`balloon` is arithmetic and
takes `diameter_cm=` instead; `thermal` also `world=`). This table is what the command line offers; it imports a module
only when its campaign runs.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from protocols.json_types import JsonObject


@dataclass(frozen=True)
class Campaign:
    module: str  # groundstation.programs.lockstep.campaigns.<module>
    default_n: int  # keeps each campaign under ~10 s
    default_wind_mps: float


CAMPAIGNS: dict[str, Campaign] = {
    "speed": Campaign("speed", 20, 0.0),
    "altitude-step": Campaign("altitude_step", 200, 0.5),
    "faults": Campaign("faults", 50, 1.0),
    "recovery-bound": Campaign("recovery_bound", 50, 2.0),
    "lifetime": Campaign("lifetime", 1, 0.0),
    "balloon": Campaign("balloon", 1, 0.0),
    "energy": Campaign("energy", 3, 0.0),
    "thermal": Campaign("thermal", 1, 0.0),  # (one survey of a block takes about 40 s: surveys cannot share a batch)
    "tracking": Campaign("tracking", 1, 0.0),  # (a 20 m walk rendered and detected frame by frame: about 30 s)
}


def run(name: str, **kwargs: Any) -> JsonObject:
    """Fly campaign `name` with its module's `run` (ValueError for a bad argument)."""
    result: JsonObject = importlib.import_module(f"{__name__}.{CAMPAIGNS[name].module}").run(**kwargs)
    return result
