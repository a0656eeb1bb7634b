"""What a survey gives its user: the thermal map as a PNG with its colour scale and the roofs
outlined and numbered, the height map likewise, and the per-roof table as CSV with units in the
header (the table a municipality reads the heat escaping from)."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence

import cv2
import numpy as np

from groundstation.core.mapping.roofs import FoundRoof, RoofMatch, Roofs
from groundstation.core.thermal import inferno

UNKNOWN_RGB = (200, 200, 200)
OUTLINE_RGB = (0, 220, 255)
SCALE_PX = 4  # screen pixels a cell (5 cm cells: 20 px a metre)
BAR_PX = 70

ROOF_COLUMNS = (
    ("roof", "", lambda r: r.roof), ("x", "m", lambda r: r.x_m), ("y", "m", lambda r: r.y_m),
    ("area", "m2", lambda r: r.area_m2), ("height", "m", lambda r: r.height_m),
    ("imaged", "%", lambda r: r.imaged_pct), ("mean", "C", lambda r: r.mean_c), ("median", "C", lambda r: r.median_c),
    ("max", "C", lambda r: r.max_c), ("warm_threshold", "C", lambda r: r.warm_threshold_c),
    ("warm_area", "m2", lambda r: r.warm_area_m2), ("warm_share", "%", lambda r: r.warm_share_pct),
    ("warm_regions", "", lambda r: len(r.warm_regions)),
)


def colour_range(values: np.ndarray) -> tuple[float, float]:
    """The colour scale's ends: the 1st and 99.5th percentiles of what was seen (one hot leak
    does not wash the rest of the map out)."""
    seen = values[np.isfinite(values)]
    if not len(seen):
        return 0.0, 1.0
    lo, hi = (float(v) for v in np.percentile(seen, [1.0, 99.5]))
    return lo, max(hi, lo + 0.5)


def _picture(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The map as RGB, +y up, each cell SCALE_PX square, unknown cells grey."""
    rgb = inferno(np.nan_to_num(values, nan=lo), lo, hi).copy()
    rgb[~np.isfinite(values)] = UNKNOWN_RGB
    return np.repeat(np.repeat(rgb[::-1], SCALE_PX, axis=0), SCALE_PX, axis=1)


def _outline(rgb: np.ndarray, roofs: Roofs) -> None:
    for roof in roofs.roofs:
        mask = (roofs.labels[::-1] == roof.roof).astype(np.uint8)
        mask = np.repeat(np.repeat(mask, SCALE_PX, axis=0), SCALE_PX, axis=1)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(rgb, contours, -1, OUTLINE_RGB, 2)
        ys, xs = np.nonzero(mask)
        if len(xs):
            cv2.putText(rgb, str(roof.roof), (int(xs.mean()) - 6, int(ys.mean()) + 6), cv2.FONT_HERSHEY_SIMPLEX,
                        0.6, OUTLINE_RGB, 2, cv2.LINE_AA)


def _bar(height: int, lo: float, hi: float, unit: str) -> np.ndarray:
    """The colour scale: its unit on top, hottest at the top, its ends and middle written beside it."""
    bar = np.full((height, BAR_PX, 3), 255, np.uint8)
    top = 24
    ramp = np.linspace(hi, lo, max(height - top - 8, 2))[:, None]
    bar[top:top + len(ramp), 6:22] = inferno(np.repeat(ramp, 16, axis=1), lo, hi)
    cv2.putText(bar, unit, (8, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    for frac in (0.0, 0.5, 1.0):
        y = int(top + frac * (len(ramp) - 1))
        cv2.putText(bar, f"{hi - frac * (hi - lo):.1f}", (25, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return bar


def map_png(values: np.ndarray, roofs: Roofs, unit: str) -> bytes:
    """A map (+y up) as PNG bytes: colour-mapped, the roofs outlined and numbered, its scale beside it."""
    lo, hi = colour_range(values)
    rgb = _picture(values, lo, hi)
    _outline(rgb, roofs)
    rgb = np.concatenate([rgb, _bar(rgb.shape[0], lo, hi, unit)], axis=1)
    ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return png.tobytes()


def roof_table_csv(roofs: Sequence[FoundRoof], matches: Sequence[RoofMatch] = ()) -> str:
    """One row a roof found, units in the header; with `matches`, the world roof each one is."""
    by_found = {m.found: m for m in matches if m.found is not None}
    out = io.StringIO()
    w = csv.writer(out)
    header = [f"{name} [{unit}]" if unit else name for name, unit, _ in ROOF_COLUMNS]
    w.writerow(header + (["world_roof", "world_area [m2]", "area_error [%]"] if matches else []))
    for r in roofs:
        row = [get(r) for _, _, get in ROOF_COLUMNS]
        if matches:
            m = by_found.get(r.roof)
            row += [m.name, m.true_area_m2, m.area_error_pct] if m else ["", "", ""]
        w.writerow(["" if v is None else v for v in row])
    return out.getvalue()
