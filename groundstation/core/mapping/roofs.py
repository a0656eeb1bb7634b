"""The roofs found in the height map without the world file, as a real vehicle must: connected
regions standing above the ground (the lowest of what was sampled), and each roof's figures: its area, mean and maximum
temperature, and the area of its warm regions (above its median + 3 C unless the user sets the
threshold), in m2 and as a share of the roof: the heat-escape figure a municipality asks for.

The ToF samples one spot, so a survey's transects leave the height map in stripes a transect
spacing apart, and a roof's edge between two of them is only known to within that spacing. There
the thermal map, 5 cm sharp, places the edge where a roof and the ground differ in temperature by
more than the sensor's noise; where they do not, the edge stays midway (nearest sample)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from groundstation.core.mapping.grid import Grid
from groundstation.core.mapping.height_map import HeightMap
from protocols.world import covers

ROOF_MIN_HEIGHT_M = 0.1  # above the ground: a roof, not the floor's noise
GROUND_PERCENTILE = 5.0  # the ground: this low a percentile of the heights sampled (the take-off spot may be a roof)
ROOF_MIN_AREA_M2 = 0.25
WARM_ABOVE_MEDIAN_C = 3.0  # the default warm threshold: a roof's median + 3 C
CONTRAST_MIN_C = 1.0  # roof and ground this far apart in temperature: the thermal map places the edge
WARM_MIN_CELLS = 4  # a warm region smaller than this (0.01 m2 at 5 cm cells) is the sensor's noise
LEAK_PROMINENCE_C = 2.0  # two warm peaks each this far above the saddle between them: two leaks
LEAK_LEVEL_STEP_C = 0.25  # the levels a warm region is cut at, looking for such a saddle


@dataclass(frozen=True)
class WarmRegion:
    x_m: float  # its centroid
    y_m: float
    area_m2: float
    max_c: float


@dataclass(frozen=True)
class FoundRoof:
    roof: int  # 1.. in the order found (lowest y first)
    x_m: float  # its centroid
    y_m: float
    area_m2: float
    height_m: float  # above the ground found
    imaged_pct: float  # the share of its area the thermal map saw
    mean_c: float | None
    median_c: float | None
    max_c: float | None
    warm_threshold_c: float | None
    warm_area_m2: float
    warm_share_pct: float
    warm_regions: tuple[WarmRegion, ...]


@dataclass(frozen=True)
class Roofs:
    labels: np.ndarray  # (ny, nx): 0 ground or unknown, k roof k
    roofs: tuple[FoundRoof, ...]


def _components(mask: np.ndarray) -> tuple[int, np.ndarray]:
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return n - 1, labels


def _nearest_roof(coarse: np.ndarray, within_cells: float) -> np.ndarray:
    """For each cell, the coarse roof nearest it within `within_cells` (0: none)."""
    if not coarse.any():
        return np.zeros(coarse.shape, np.int32)
    dist, near = cv2.distanceTransformWithLabels((coarse == 0).astype(np.uint8), cv2.DIST_L2, 5,
                                                 labelType=cv2.DIST_LABEL_PIXEL)
    owner = np.zeros(int(near.max()) + 1, np.int32)
    owner[near[coarse > 0]] = coarse[coarse > 0]
    return np.where(dist <= within_cells, owner[near], 0)


def _refine(coarse: np.ndarray, sampled: np.ndarray, temp: np.ndarray, within_cells: float) -> np.ndarray:
    """The coarse roofs' edges between samples moved to where the thermal map says roof or ground."""
    ground = sampled & (coarse == 0) & np.isfinite(temp)
    if ground.sum() < 3:
        return coarse
    t_ground = float(np.median(temp[ground]))
    near = _nearest_roof(coarse, within_cells)
    out = coarse.copy()
    for k in range(1, int(coarse.max()) + 1):
        core = sampled & (coarse == k) & np.isfinite(temp)
        if core.sum() < 3:
            continue
        t_roof = float(np.median(temp[core]))
        if abs(t_roof - t_ground) < CONTRAST_MIN_C:
            continue  # (the same temperature as the ground: the edge stays midway)
        roof_like = np.abs(temp - t_roof) < np.abs(temp - t_ground)
        open_ = ~sampled & np.isfinite(temp)
        out[open_ & (coarse == k) & ~roof_like] = 0
        out[open_ & (coarse == 0) & (near == k) & roof_like] = k
    return out


def find_roofs(heights: HeightMap, temp_c: np.ndarray | None, within_m: float,
               warm_threshold_c: float | None = None) -> Roofs:
    """The roofs in `heights` (cells filled from samples within `within_m`, the transect spacing),
    edges placed by the thermal map `temp_c` where it has them, with their figures. A warm region
    is above `warm_threshold_c`, or where that is None, above each roof's median + 3 C."""
    grid = heights.grid
    filled, _ = heights.filled(within_m)
    sampled = heights.samples > 0
    if not sampled.any():
        return Roofs(np.zeros(grid.shape, np.int32), ())
    ground = float(np.percentile(heights.surface()[sampled], GROUND_PERCENTILE))
    with np.errstate(invalid="ignore"):
        n, coarse = _components(filled > ground + ROOF_MIN_HEIGHT_M)
    if temp_c is not None and n:  # (then split again: a street the transects missed parts two roofs)
        n, coarse = _components(_refine(coarse, sampled, temp_c, within_m / grid.cell_m) > 0)
    roofs: list[FoundRoof] = []
    labels = np.zeros(grid.shape, np.int32)
    for k in range(1, n + 1):
        cells = coarse == k
        if cells.sum() * grid.cell_area_m2 < ROOF_MIN_AREA_M2:
            continue
        labels[cells] = len(roofs) + 1
        roofs.append(_figures(len(roofs) + 1, cells, heights, temp_c, warm_threshold_c, ground))
    return Roofs(labels, tuple(roofs))


def _figures(roof: int, cells: np.ndarray, heights: HeightMap, temp_c: np.ndarray | None,
             warm_threshold_c: float | None, ground: float) -> FoundRoof:
    grid = heights.grid
    xs, ys = grid.centres()
    area = float(cells.sum() * grid.cell_area_m2)
    sampled = heights.surface()[cells & (heights.samples > 0)] - ground
    seen = cells & np.isfinite(temp_c) if temp_c is not None else np.zeros_like(cells)
    t = temp_c[seen] if temp_c is not None else np.array([])
    if not len(t):
        return FoundRoof(roof, round(float(xs[cells].mean()), 3), round(float(ys[cells].mean()), 3), round(area, 3),
                         round(float(np.median(sampled)), 3), 0.0, None, None, None, None, 0.0, 0.0, ())
    assert temp_c is not None
    median = float(np.median(t))
    threshold = median + WARM_ABOVE_MEDIAN_C if warm_threshold_c is None else warm_threshold_c
    regions = _warm_regions(seen & (temp_c > threshold), temp_c, grid)
    warm_area = sum(r.area_m2 for r in regions)
    return FoundRoof(roof, round(float(xs[cells].mean()), 3), round(float(ys[cells].mean()), 3), round(area, 3),
                     round(float(np.median(sampled)), 3), round(100.0 * float(seen.sum() / cells.sum()), 1),
                     round(float(t.mean()), 2), round(median, 2), round(float(t.max()), 2), round(threshold, 2),
                     round(warm_area, 3), round(100.0 * warm_area / area, 2), regions)


def _warm_regions(warm: np.ndarray, temp_c: np.ndarray, grid: Grid) -> tuple[WarmRegion, ...]:
    """The warm regions, one per leak: a connected warm area holding two peaks that each stand
    LEAK_PROMINENCE_C above the saddle between them (two leaks whose blur has run together) is
    parted between them, each cell to the nearer peak's core, so the centroids are the leaks'."""
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(warm.astype(np.uint8), connectivity=8)
    out = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < WARM_MIN_CELLS:
            continue
        left, top, w, h = (int(v) for v in stats[k, :4])  # (the region's box: a live map may be millions of cells)
        box = (slice(top, top + h), slice(left, left + w))
        area, temp = labels[box] == k, temp_c[box]
        cores = _cores(area, temp, float(temp[area].min()))
        centres = [centroids[k]] if len(cores) == 1 else [_centroid(core, left, top) for core in cores]
        for part, (cx, cy) in zip(_parted(area, cores), centres, strict=True):
            x, y = grid.x0 + (cx + 0.5) * grid.cell_m, grid.y0 + (cy + 0.5) * grid.cell_m
            out.append(WarmRegion(round(float(x), 3), round(float(y), 3),
                                  round(float(part.sum() * grid.cell_area_m2), 4), round(float(temp[part].max()), 2)))
    return tuple(out)


def _centroid(cells: np.ndarray, left: int, top: int) -> tuple[float, float]:
    rows, cols = np.nonzero(cells)
    return left + float(cols.mean()), top + float(rows.mean())


def _cores(area: np.ndarray, temp_c: np.ndarray, level: float) -> list[np.ndarray]:
    """The leaks' cores in one connected warm `area` (which is above `level`): cut at rising
    levels until it falls apart into two or more parts that each rise LEAK_PROMINENCE_C above the
    cut (then each of them in turn), or into none (then it is one leak)."""
    top = float(temp_c[area].max())
    lv = level + LEAK_LEVEL_STEP_C
    while lv < top - LEAK_PROMINENCE_C:
        n, labels, stats, _ = cv2.connectedComponentsWithStats((area & (temp_c > lv)).astype(np.uint8), connectivity=8)
        parts = [labels == j for j in range(1, n) if stats[j, cv2.CC_STAT_AREA] >= WARM_MIN_CELLS]
        peaks = [p for p in parts if float(temp_c[p].max()) - lv >= LEAK_PROMINENCE_C]
        if len(peaks) >= 2:
            return [core for p in peaks for core in _cores(p, temp_c, lv)]
        lv += LEAK_LEVEL_STEP_C
    return [area]


def _parted(area: np.ndarray, cores: list[np.ndarray]) -> list[np.ndarray]:
    """`area` shared among its `cores`, each cell to the nearest (one core: the whole area)."""
    if len(cores) == 1:
        return [area]
    seeds = np.ones(area.shape, np.uint8)
    for core in cores:
        seeds[core] = 0
    _, nearest = cv2.distanceTransformWithLabels(seeds, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    return [area & np.isin(nearest, nearest[core]) for core in cores]  # (a core's cells are their own nearest)


@dataclass(frozen=True)
class RoofMatch:
    """A roof of the world against the one found over most of it (the emulated vehicle's check)."""

    name: str
    true_area_m2: float
    found: int | None  # the found roof's number, None: not found
    found_area_m2: float
    area_error_pct: float | None


def against_world(found: Roofs, grid: Grid, outlines: Sequence[tuple[str, Sequence[tuple[float, float]]]],
                  inside: np.ndarray | None = None) -> list[RoofMatch]:
    """Each world roof (name, corners) the survey covered (wholly inside `inside`, a mask of the
    surveyed cells, where given) against the found roof that overlaps it most."""
    xs, ys = grid.centres()
    out = []
    for name, corners in outlines:
        truth = covers(corners, xs, ys)
        if not truth.any() or (inside is not None and (truth & ~inside).any()):
            continue
        overlap = np.bincount(found.labels[truth], minlength=len(found.roofs) + 1)[1:]
        true_area = float(truth.sum() * grid.cell_area_m2)
        if not overlap.any():
            out.append(RoofMatch(name, round(true_area, 3), None, 0.0, None))
            continue
        best = int(np.argmax(overlap)) + 1
        area = found.roofs[best - 1].area_m2
        out.append(RoofMatch(name, round(true_area, 3), best, area, round(100.0 * (area - true_area) / true_area, 1)))
    return out

