"""A survey's maps built as its messages come, live on the station, from a recorded log and in the
lockstep campaign alike (one code path): poses feed the height map and are kept a few seconds so
that each thermal frame is projected from the pose of the moment its first chunk came.

A pose's range is the ToF's own reading, not the estimator's separation: the estimator takes a
roof's edge for terrain only once the step has lasted, and its separation meanwhile would move
every edge the height map finds by the distance flown in that time (six readings: 2 cm at
0.3 m/s), one way per transect."""

from __future__ import annotations

import bisect
from collections import deque
from collections.abc import Sequence

import numpy as np

from groundstation.core.mapping.grid import Grid
from groundstation.core.mapping.height_map import HeightMap
from groundstation.core.mapping.roofs import Roofs, find_roofs
from groundstation.core.mapping.thermal_map import ThermalMap
from groundstation.core.mission.model import Mission
from groundstation.core.mission.survey import Survey, map_area, spacing_m
from protocols.telemetry import TOF_MAX_M, TOF_MIN_M

POSE_KEEP_S = 5.0
SURFACE_EVERY = 4  # frames between refreshes of the height map the frames are projected onto
MAX_POSE_GAP_NS = 200_000_000  # a frame with no pose this near it is not placed (a gap in the log)


def survey_grid(surveys: Sequence[Survey]) -> Grid:
    """The cells over the surveys' polygons and what their frames see beyond the edges."""
    lo, hi, cell_m = map_area(surveys)
    return Grid.around(lo, hi, cell_m)


class SurveyMapper:
    def __init__(self, grid: Grid, within_m: float) -> None:
        """`within_m`: how far the height map's samples are spread (the transect spacing)."""
        self.grid, self.within_m = grid, within_m
        self.heights = HeightMap(grid)
        self.thermal = ThermalMap(grid)
        # Each source's (vehicle's) recent poses: a fleet's frames build one map, each placed from its own vehicle's.
        self._recent: dict[str, tuple[deque[int], deque[tuple[float, float, float, float, float]]]] = {}
        self._surface: np.ndarray | None = None
        self.frames_placed = self.frames_unplaced = 0

    @classmethod
    def for_mission(cls, mission: Mission) -> SurveyMapper | None:
        """The mapper for a mission's surveys (None: it has none)."""
        if not mission.surveys:
            return None
        return cls(survey_grid(mission.surveys), max(spacing_m(s)[0] for s in mission.surveys))

    def pose(self, t_ns: int, x: float, y: float, z: float, yaw: float, range_m: float, source: str = "") -> None:
        """The estimate at t_ns, position (m) and yaw (rad), and the ToF's range then (m), of the
        vehicle `source`."""
        if not TOF_MIN_M <= range_m <= TOF_MAX_M:
            return  # (out of the ToF's range: no height, no depth)
        self.heights.add(np.array([x]), np.array([y]), np.array([z]), np.array([range_m]))
        times, poses = self._recent.setdefault(source, (deque(), deque()))
        times.append(t_ns)
        poses.append((x, y, z, yaw, range_m))
        while times and times[0] < t_ns - POSE_KEEP_S * 1e9:
            times.popleft()
            poses.popleft()

    def frame(self, t_ns: int, celsius: np.ndarray, source: str = "") -> bool:
        """A thermal frame (24, 32) taken at t_ns by the vehicle `source`, placed from its nearest
        pose; False if none is near."""
        times, poses = self._recent.get(source, (deque(), deque()))
        i = bisect.bisect_left(times, t_ns)
        near = [j for j in (i - 1, i) if 0 <= j < len(times)]
        if not near:
            self.frames_unplaced += 1
            return False
        j = min(near, key=lambda j: abs(times[j] - t_ns))
        if abs(times[j] - t_ns) > MAX_POSE_GAP_NS:
            self.frames_unplaced += 1
            return False
        if self._surface is None or self.frames_placed % SURFACE_EVERY == 0:
            self._surface = self.heights.filled(self.within_m)[0]
        x, y, z, yaw, sep = poses[j]
        self.thermal.add(celsius, x, y, z, yaw, sep, self._surface)
        self.frames_placed += 1
        return True

    def roofs(self, warm_threshold_c: float | None = None) -> Roofs:
        return find_roofs(self.heights, self.thermal.mean_c(), self.within_m, warm_threshold_c)
