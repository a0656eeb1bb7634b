"""The vehicle's parameters through cflib: the whole TOC with the last values read, and a write
the vehicle confirms, refused before it goes out when the value does not fit the parameter's C
type (cflib would pack it wrongly, or raise deep in its own thread)."""

from __future__ import annotations

import math
import threading
import time
from typing import Literal

from cflib.crazyflie import Crazyflie
from cflib.crazyflie.param import ParamTocElement

from groundstation.adapters.link.errors import LinkError
from protocols.logblocks import FLOAT_CTYPES, VALUE_RANGE
from protocols.status import ParamInfo


class ParamRefused(ValueError):
    """A write that cannot be made: `why` is "unknown", "read-only" or "value"."""

    def __init__(self, reason: str, why: Literal["unknown", "read-only", "value"]) -> None:
        super().__init__(reason)
        self.why = why


def read_all(cf: Crazyflie) -> dict[str, ParamInfo]:
    """Every parameter in the vehicle's TOC: its last known value, C type and writability."""
    out = {}
    for group, names in sorted(cf.param.toc.toc.items()):
        for name, el in sorted(names.items()):
            value = cf.param.values.get(group, {}).get(name)
            full = f"{group}.{name}"
            out[full] = ParamInfo(
                full, None if value is None else float(value), el.ctype, el.access == ParamTocElement.RW_ACCESS
            )
    return out


def check_value(name: str, ctype: str, value: float) -> None:
    """ParamRefused unless `value` fits C type `ctype` (whole numbers for the integer types)."""
    lo, hi = VALUE_RANGE.get(ctype, (-math.inf, math.inf))
    if not (math.isfinite(value) and lo <= value <= hi and (ctype in FLOAT_CTYPES or value == int(value))):
        raise ParamRefused(f"{name} is {ctype}: {value} does not fit (range {lo}..{hi})", "value")


def write(cf: Crazyflie, name: str, value: float, timeout_s: float = 2.0) -> float:
    """Write a parameter and wait for the vehicle to confirm it; returns the value it took."""
    el = cf.param.toc.get_element_by_complete_name(name)
    if el is None:
        raise ParamRefused(f"the vehicle has no parameter {name!r}", "unknown")
    check_value(name, el.ctype, value)
    if el.access != ParamTocElement.RW_ACCESS:
        raise ParamRefused(f"{name} is read-only", "read-only")
    group, short = name.split(".", 1)
    # A write before cflib has read every value back after connecting would be undone in its
    # cache by the read's older answer (the vehicle keeps the write): wait for the read first.
    deadline = time.monotonic() + timeout_s
    while not cf.param.is_updated and time.monotonic() < deadline:
        time.sleep(0.02)
    if not cf.param.is_updated:
        raise LinkError(f"the vehicle's parameters were not all read within {timeout_s} s: {name} not written")
    confirmed, got = threading.Event(), []

    def on_update(_name: str, v: str) -> None:
        got.append(float(v))
        confirmed.set()

    cf.param.add_update_callback(group=group, name=short, cb=on_update)
    try:
        cf.param.set_value(name, value)
        if not confirmed.wait(timeout_s):
            raise LinkError(f"the vehicle did not confirm {name} within {timeout_s} s")
    finally:
        cf.param.remove_update_callback(group=group, name=short, cb=on_update)
    return got[-1]
