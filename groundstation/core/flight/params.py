"""The flight parameters a researcher tunes before flying a BEAVIS: our fault detector's thresholds
and the recovery controller's gains. `beavis-gs tune` writes them as a parameter file, and
`serve`, `fly` and `campaign` fly with one (`--params FILE`); without one they fly the defaults
of `BeavisConfig` and `ControllerConfig`.

The file is JSON: {"format": FORMAT, "fault_monitor": {...}, "controller": {...}, "provenance":
{...}}. Each section names every one of its tunable keys (`TUNABLE`), each a finite number in its
range; a missing, unknown or out-of-range key is refused by name, so a file written for another
build never flies half-read. `provenance` (how the set was found, its held-out figures) is kept
as it is and never read back into the flight.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

from groundstation.core.flight.controller import ControllerConfig
from groundstation.core.flight.fault_monitor import BeavisConfig

FORMAT = "beavis-gs flight params 1"

# Every tunable key with the range a file may set it in: wide enough for any search, narrow enough
# that a typo (a threshold of 6000, a negative gain) is refused rather than flown.
TUNABLE: dict[str, dict[str, tuple[float, float]]] = {
    "fault_monitor": {
        "threshold": (5.0, 500.0),  # CUSUM alarm level
        "evidence_scale": (0.001, 1.0),
        "min_loss": (0.05, 0.95),
        "freeze_ratio": (0.05, 0.95),
        "baseline_tau_s": (0.2, 30.0),
        "noise_tau_s": (0.2, 30.0),
    },
    "controller": {
        "recover_speed": (0.05, 2.0),  # m/s
        "recover_speed_gain": (0.01, 3.0),  # 1/s
        "recover_sink_floor": (0.02, 0.5),  # m/s
        "recover_min_time_s": (0.1, 5.0),
        "recover_kv": (0.0, 5.0),  # 1/s
        "recover_sink_limit": (0.05, 1.5),  # m/s
        "recover_window_rad": (0.1, 1.57),
        "recover_push_gain": (0.1, 10.0),
        "recover_spin_rate": (0.2, 8.0),  # rad/s
        "recover_spin_gain": (0.0, 3.0),  # N per rad/s
        "recover_spin_max": (0.5, 12.0),  # rad/s
    },
}


class ParamsError(ValueError):
    """A parameter file that cannot be flown: the message names the file and the key."""


class FlightParams(NamedTuple):
    """The tuned sections, whole (the untuned fields keep their defaults); picklable, so a
    campaign's workers and the flight process receive it as it is."""

    controller: ControllerConfig = ControllerConfig()
    fault_monitor: BeavisConfig = BeavisConfig()

    def values(self) -> dict[str, float]:
        """The tunable values, as "section.key"."""
        sections = self.to_json()
        return {f"{section}.{key}": v for section in TUNABLE for key, v in sections[section].items()}

    def with_values(self, values: Mapping[str, float]) -> FlightParams:
        """These values ("section.key") in place of the current ones (ParamsError for a key that is
        not tunable or a value outside its range)."""
        nested: dict[str, dict[str, Any]] = {section: {} for section in TUNABLE}
        for name, value in values.items():
            section, _, key = name.partition(".")
            nested.setdefault(section, {})[key] = value
        current = self.to_json()
        for section in TUNABLE:
            nested[section] = {**current[section], **nested[section]}
        return from_json({**current, **nested}, "the values given")

    def to_json(self, provenance: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The parameter file's object."""
        out: dict[str, Any] = {"format": FORMAT}
        for section, keys in TUNABLE.items():
            out[section] = {key: float(getattr(getattr(self, section), key)) for key in keys}
        if provenance is not None:
            out["provenance"] = dict(provenance)
        return out


def from_json(obj: Any, source: str) -> FlightParams:  # (Any: a parsed JSON document, checked here)
    """The parameters in `obj` (a parameter file's parsed JSON, from `source`), or ParamsError
    naming the first thing wrong with it."""
    if not isinstance(obj, dict):
        raise ParamsError(f"{source}: a parameter file is a JSON object, not {type(obj).__name__}")
    if obj.get("format") != FORMAT:
        raise ParamsError(f"{source}: \"format\" must be {FORMAT!r}, got {obj.get('format')!r}")
    unknown = sorted(set(obj) - {"format", "provenance", *TUNABLE})
    if unknown:
        raise ParamsError(f"{source}: unknown section {unknown[0]!r} (known: {', '.join(TUNABLE)}, provenance)")
    sections: dict[str, dict[str, Any]] = {}  # (Any: each NamedTuple's _replace is typed per field)
    for section, ranges in TUNABLE.items():
        given = obj.get(section)
        if not isinstance(given, dict):
            raise ParamsError(f"{source}: section {section!r} is missing (it sets {', '.join(ranges)})")
        for key in sorted(set(given) - set(ranges)):
            raise ParamsError(f"{source}: {section}.{key} is not a tunable parameter (known: {', '.join(ranges)})")
        sections[section] = {key: _value(source, f"{section}.{key}", given.get(key, _MISSING), lo, hi)
                             for key, (lo, hi) in ranges.items()}
    ctl = sections["controller"]
    if ctl["recover_spin_max"] <= ctl["recover_spin_rate"]:
        raise ParamsError(f"{source}: controller.recover_spin_max ({ctl['recover_spin_max']:g}) must exceed "
                          f"controller.recover_spin_rate ({ctl['recover_spin_rate']:g})")
    return FlightParams(ControllerConfig()._replace(**ctl), BeavisConfig()._replace(**sections["fault_monitor"]))


_MISSING = object()


def _value(source: str, name: str, value: Any, lo: float, hi: float) -> float:  # (Any: from JSON, checked)
    if value is _MISSING:
        raise ParamsError(f"{source}: {name} is missing")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParamsError(f"{source}: {name} must be a finite number, got {value!r}")
    if not lo <= value <= hi:
        raise ParamsError(f"{source}: {name} = {value:g} is outside its range {lo:g}..{hi:g}")
    return float(value)
