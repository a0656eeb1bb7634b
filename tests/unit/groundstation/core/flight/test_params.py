"""The parameter file (groundstation/core/flight/params.py, programs/apps/params_file.py): a
round trip keeps every value, the flight core flies what it says, and a file with a key missing,
unknown or out of range is refused by name, never half-read; a file is never written over."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.fault_monitor import BeavisDetector
from groundstation.core.flight.params import FORMAT, TUNABLE, FlightParams, ParamsError, from_json
from groundstation.programs.apps.params_file import read_params, write_params

TUNED = {"fault_monitor.threshold": 75.0, "controller.recover_speed": 0.8, "controller.recover_push_gain": 3.1}


def test_a_parameter_file_round_trips_every_value_and_keeps_its_provenance(tmp_path: Path) -> None:
    params = FlightParams().with_values(TUNED)
    path = tmp_path / "tuned.json"
    write_params(params, path, {"objective": "recovery at wind 2.5", "held_out": {"recovered_fraction": 0.97}})
    back = read_params(path)
    assert back == params and back.values() == {**FlightParams().values(), **TUNED}
    assert json.loads(path.read_text())["provenance"]["held_out"]["recovered_fraction"] == 0.97
    assert list(tmp_path.iterdir()) == [path]  # (no part-file left beside it)


def test_the_flight_core_flies_the_files_values() -> None:
    core = FlightCore(3, params=FlightParams().with_values(TUNED), shadows=("paper",))
    assert isinstance(core.monitor, BeavisDetector) and core.monitor.cfg.threshold == 75.0
    assert core.controller.cfg.recover_speed == 0.8 and core.controller.cfg.recover_push_gain == 3.1
    core.reset_faults()  # (a motor checked on the ground: the detector starts afresh, on the same values)
    assert isinstance(core.monitor, BeavisDetector) and core.monitor.cfg.threshold == 75.0
    default = FlightCore(1).monitor
    assert isinstance(default, BeavisDetector) and default.cfg.threshold == 60.0


def _file(**changes: Any) -> dict[str, Any]:
    obj = FlightParams().to_json()
    for name, value in changes.items():
        section, _, key = name.partition("__")
        if value is _DROP:
            del obj[section][key]
        else:
            obj[section][key] = value
    return obj


_DROP = object()


@pytest.mark.parametrize("obj, message", [
    (_file(fault_monitor__threshold=_DROP), "fault_monitor.threshold is missing"),
    (_file(controller__recover_speeed=0.6), "controller.recover_speeed is not a tunable parameter"),
    (_file(fault_monitor__threshold=6000.0), "fault_monitor.threshold = 6000 is outside its range 5..500"),
    (_file(controller__recover_kv=-1.0), "controller.recover_kv = -1 is outside its range"),
    (_file(controller__recover_kv="0.6"), "controller.recover_kv must be a finite number, got '0.6'"),
    (_file(controller__recover_kv=True), "controller.recover_kv must be a finite number, got True"),
    (_file(controller__recover_kv=None), "controller.recover_kv must be a finite number, got None"),
    (_file(controller__recover_kv=math.nan), "controller.recover_kv must be a finite number"),
    (_file(controller__recover_spin_max=1.5), "recover_spin_max (1.5) must exceed controller.recover_spin_rate"),
    ({**_file(), "format": "something else"}, f"\"format\" must be {FORMAT!r}"),
    ({**_file(), "estimator": {}}, "unknown section 'estimator'"),
    ({k: v for k, v in _file().items() if k != "controller"}, "section 'controller' is missing"),
    ([1, 2], "a parameter file is a JSON object, not list"),
])
def test_a_file_that_cannot_be_flown_is_refused_by_name(obj: Any, message: str) -> None:
    with pytest.raises(ParamsError, match="^tuned.json: .*") as err:
        from_json(obj, "tuned.json")
    assert message in str(err.value)


def test_every_tunable_default_is_in_its_own_range() -> None:
    values = FlightParams().values()
    for section, ranges in TUNABLE.items():
        for key, (lo, hi) in ranges.items():
            assert lo <= values[f"{section}.{key}"] <= hi, (section, key)


def test_a_file_is_never_written_over_and_an_unreadable_one_is_named(tmp_path: Path) -> None:
    path = tmp_path / "tuned.json"
    path.write_text("{}")
    with pytest.raises(ParamsError, match="exists already"):
        write_params(FlightParams(), path, {})
    assert path.read_text() == "{}"
    with pytest.raises(ParamsError, match="not JSON"):
        (tmp_path / "bad.json").write_text("{not json")
        read_params(tmp_path / "bad.json")
    with pytest.raises(ParamsError, match="nested too deeply"):
        (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
        read_params(tmp_path / "deep.json")
    with pytest.raises(ParamsError, match="nowhere.json: cannot read it"):
        read_params(tmp_path / "nowhere.json")
    with pytest.raises(ParamsError, match="no such directory"):
        write_params(FlightParams(), tmp_path / "missing" / "tuned.json", {})
