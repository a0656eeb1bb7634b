"""What a survey gives its user: the thermal map as a PNG with its colour scale, axes in metres in
the room's frame and the roofs outlined, numbered and (where the station knows the block) named,
the height map likewise, and the per-roof table as CSV with units in the header (the table a
municipality reads the heat escaping from).

The colour scale keeps both the roofs' few degrees and the leaks: its lower four fifths span the
1st to the 99th percentile of what was seen, its top fifth from there to the hottest cell, so a
leak is never clipped to the scale's end and the roofs are not washed out by it."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence

import cv2
import numpy as np

from groundstation.core.mapping.grid import Grid
from groundstation.core.mapping.roofs import FoundRoof, RoofMatch, Roofs
from groundstation.core.thermal import inferno

UNKNOWN_RGB = (200, 200, 200)
OUTLINE_RGB = (0, 220, 255)
SCALE_PX = 4  # screen pixels a cell (5 cm cells: 20 px a metre)
BAR_PX = 70
AXIS_PX = 44  # the margins the axes' ticks and labels are written in (left, and below)
KNEE = 0.8  # the share of the colour scale the 1st-99th percentile takes; the top is the hottest cells'

ROOF_COLUMNS = (
    ("roof", "", lambda r: r.roof), ("x", "m", lambda r: r.x_m), ("y", "m", lambda r: r.y_m),
    ("area", "m2", lambda r: r.area_m2), ("height", "m", lambda r: r.height_m),
    ("imaged", "%", lambda r: r.imaged_pct), ("mean", "C", lambda r: r.mean_c), ("median", "C", lambda r: r.median_c),
    ("max", "C", lambda r: r.max_c), ("warm_threshold", "C", lambda r: r.warm_threshold_c),
    ("warm_area", "m2", lambda r: r.warm_area_m2), ("warm_share", "%", lambda r: r.warm_share_pct),
    ("warm_regions", "", lambda r: len(r.warm_regions)),
)


def colour_range(values: np.ndarray) -> tuple[float, float, float]:
    """The colour scale's low end, its knee and its high end: the 1st and 99th percentiles of
    what was seen and its maximum (the knee sits at the top when nothing stands out)."""
    seen = values[np.isfinite(values)]
    if not len(seen):
        return 0.0, 1.0, 1.0
    lo, knee = (float(v) for v in np.percentile(seen, [1.0, 99.0]))
    knee = max(knee, lo + 0.5)
    return lo, knee, max(float(seen.max()), knee)


def shade(values: np.ndarray, lo: float, knee: float, hi: float) -> np.ndarray:
    """Values as inferno RGB on the two-part scale."""
    if hi > knee:
        share = np.interp(values, [lo, knee, hi], [0.0, KNEE, 1.0])
    else:
        share = np.interp(values, [lo, knee], [0.0, 1.0])
    return inferno(share, 0.0, 1.0)


def _picture(values: np.ndarray, scale: tuple[float, float, float]) -> np.ndarray:
    """The map as RGB, +y up, each cell SCALE_PX square, unknown cells grey."""
    rgb = shade(np.nan_to_num(values, nan=scale[0]), *scale).copy()
    rgb[~np.isfinite(values)] = UNKNOWN_RGB
    return np.repeat(np.repeat(rgb[::-1], SCALE_PX, axis=0), SCALE_PX, axis=1)


def _outline(rgb: np.ndarray, roofs: Roofs, names: dict[int, str]) -> None:
    for roof in roofs.roofs:
        mask = (roofs.labels[::-1] == roof.roof).astype(np.uint8)
        mask = np.repeat(np.repeat(mask, SCALE_PX, axis=0), SCALE_PX, axis=1)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(rgb, contours, -1, OUTLINE_RGB, 2)
        ys, xs = np.nonzero(mask)
        if len(xs):
            label = f"{roof.roof} {names[roof.roof]}" if names.get(roof.roof) else str(roof.roof)
            cv2.putText(rgb, label, (int(xs.mean()) - 6, int(ys.mean()) + 6), cv2.FONT_HERSHEY_SIMPLEX,
                        0.6, OUTLINE_RGB, 2, cv2.LINE_AA)


def _ticks_m(start: float, length: float) -> np.ndarray:
    """Round positions (m) along an axis from `start` over `length`: every metre, or half metre on a small map."""
    step = 0.5 if length < 3.0 else 1.0 if length < 15.0 else 5.0
    return np.arange(np.ceil(start / step) * step, start + length + 1e-9, step)


def _axes(rgb: np.ndarray, grid: Grid) -> np.ndarray:
    """The picture with a margin left and below, ticked and labelled in metres (the room's frame)."""
    h, w = rgb.shape[:2]
    out = np.full((h + AXIS_PX, w + AXIS_PX, 3), 255, np.uint8)
    out[:h, AXIS_PX:] = rgb
    black, px_m = (0, 0, 0), SCALE_PX / grid.cell_m
    font = cv2.FONT_HERSHEY_SIMPLEX
    for x in _ticks_m(grid.x0, grid.nx * grid.cell_m):
        col = AXIS_PX + round((x - grid.x0) * px_m)
        cv2.line(out, (col, h), (col, h + 5), black, 1)
        cv2.putText(out, f"{x:g}", (col - 8, h + 18), font, 0.38, black, 1, cv2.LINE_AA)
    for y in _ticks_m(grid.y0, grid.ny * grid.cell_m):
        row = h - round((y - grid.y0) * px_m)
        cv2.line(out, (AXIS_PX - 5, row), (AXIS_PX, row), black, 1)
        cv2.putText(out, f"{y:g}", (4, row + 4), font, 0.38, black, 1, cv2.LINE_AA)
    cv2.putText(out, "x (m)", (AXIS_PX + w // 2 - 16, h + 36), font, 0.42, black, 1, cv2.LINE_AA)
    cv2.putText(out, "y (m)", (2, 12), font, 0.42, black, 1, cv2.LINE_AA)
    return out


def _bar(height: int, scale: tuple[float, float, float], unit: str) -> np.ndarray:
    """The colour scale: its unit on top, hottest at the top, its ends, knee and middle written beside it."""
    lo, knee, hi = scale
    bar = np.full((height, BAR_PX, 3), 255, np.uint8)
    top = 24
    share = np.linspace(1.0, 0.0, max(height - top - 8, 2))
    bar[top:top + len(share), 6:22] = inferno(np.repeat(share[:, None], 16, axis=1), 0.0, 1.0)
    cv2.putText(bar, unit, (8, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    marks = [(0.0, lo), (KNEE / 2, (lo + knee) / 2), (KNEE, knee), (1.0, hi)] if hi > knee else [
        (0.0, lo), (0.5, (lo + knee) / 2), (1.0, knee)]
    for at, value in marks:
        y = int(top + (1.0 - at) * (len(share) - 1))
        cv2.putText(bar, f"{value:.1f}", (25, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1, cv2.LINE_AA)
    return bar


def map_png(values: np.ndarray, roofs: Roofs, unit: str, grid: Grid | None = None,
            names: dict[int, str] | None = None) -> bytes:
    """A map (+y up) as PNG bytes: colour-mapped, the roofs outlined and numbered (and named:
    `names`, found roof -> the world's name), its scale beside it, and with `grid` its axes in
    metres."""
    scale = colour_range(values)
    rgb = _picture(values, scale)
    _outline(rgb, roofs, names or {})
    if grid is not None:
        rgb = _axes(rgb, grid)
    rgb = np.concatenate([rgb, _bar(rgb.shape[0], scale, unit)], axis=1)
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
