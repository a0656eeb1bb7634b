"""A recorded flight's survey: the log's poses, ToF ranges and thermal frames fed to the station's
own `SurveyMapper` in the order they were recorded (the live map's code path), the roofs found,
and the products written: `thermal_map.png`, `height_map.png`, `roofs.csv` and `survey.json`.

The grid is the flown mission's surveys' (cell and extent); a flight that flew no survey is mapped
over where it flew, at 5 cm. Several logs (a fleet survey's vehicles', each flying a part) map
into one map over all their surveys, each log's frames placed from its own poses."""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np
from mcap.reader import make_reader

from groundstation.adapters.recorder.check import LogError
from groundstation.adapters.recorder.flight_log import UNREADABLE, FlightLog, read_flight
from groundstation.adapters.recorder.progress import open_log
from groundstation.core.mapping.grid import Grid
from groundstation.core.mapping.mapper import SurveyMapper, survey_grid
from groundstation.core.mapping.products import map_png, roof_table_csv
from groundstation.core.mapping.roofs import RoofMatch, Roofs, against_world
from groundstation.core.mission.survey import footprint_m, spacing_m
from protocols.json_types import JsonObject
from protocols.messages import FlightState, Telemetry, ThermalFrame
from protocols.status import RoofOutline
from protocols.world import covers

CELL_M = 0.05  # a flight with no survey is mapped at the survey's default cell
SPREAD_M = 0.6  # and its ToF samples spread this far (about a default survey's transect spacing)
FILES = ("thermal_map.png", "height_map.png", "roofs.csv", "survey.json")


@dataclass
class SurveyResult:
    log: FlightLog  # (the first, of several)
    mapper: SurveyMapper
    roofs: Roofs
    coverage_pct: float | None  # of the surveys' polygons, imaged; None: the flight flew no survey
    surveyed_m2: float | None
    matches: list[RoofMatch]
    logs: list[FlightLog] = dataclasses.field(default_factory=list)  # every log mapped, the first first

    def summary(self) -> JsonObject:
        g = self.mapper.grid
        return {"log": self.log.path.name, "logs": [log.path.name for log in self.logs or [self.log]],
                "frames": self.mapper.frames_placed,
                "frames_unplaced": self.mapper.frames_unplaced, "coverage_pct": self.coverage_pct,
                "surveyed_m2": self.surveyed_m2, "cell_m": g.cell_m, "origin_m": [g.x0, g.y0], "cells": [g.nx, g.ny],
                "roofs": [dataclasses.asdict(r) for r in self.roofs.roofs],
                "world_roofs": [dataclasses.asdict(m) for m in self.matches]}


def _mapper(logs: list[FlightLog]) -> SurveyMapper:
    surveys = [s for log in logs for s in (log.mission.surveys if log.mission is not None else [])]
    if surveys and all(log.mission is not None and log.mission.surveys for log in logs):
        return SurveyMapper(survey_grid(surveys), max(spacing_m(s)[0] for s in surveys))
    log = logs[0]
    x, y = log.values(FlightState, lambda m: m.x), log.values(FlightState, lambda m: m.y)
    margin = footprint_m(float(np.nanmax(log.values(FlightState, lambda m: m.sep))))[1] / 2.0
    return SurveyMapper(Grid.around((float(x.min()), float(y.min())), (float(x.max()), float(y.max())), CELL_M,
                                    margin), SPREAD_M)


def _feed(path: Path, mapper: SurveyMapper, source: str = "") -> None:
    """The log's messages to the mapper as they were recorded: each pose with the ToF's range then
    (`source`: the vehicle whose log it is, of several mapped together)."""
    range_m = float("nan")
    topics = [FlightState.TOPIC, Telemetry.TOPIC, ThermalFrame.TOPIC]
    try:
        with open_log(path) as f:
            for _s, channel, message in make_reader(f).iter_messages(topics=topics, log_time_order=True):
                if channel.message_encoding != "json":
                    continue
                m = msgspec.json.decode(message.data)
                if channel.topic == Telemetry.TOPIC:
                    range_m = m["zrange_mm"] / 1000.0
                elif channel.topic == FlightState.TOPIC:
                    mapper.pose(m["t_ns"], m["x"], m["y"], m["z"], m["yaw"], range_m, source)
                else:
                    celsius = np.asarray(m["celsius"], dtype=float).reshape(m["height"], m["width"])
                    mapper.frame(m.get("first_chunk_t_ns") or m["t_ns"], celsius, source)
    except UNREADABLE as exc:
        raise LogError(f"{path}: cannot read it: {type(exc).__name__}: {exc}") from None


def map_log(path: Path, warm_threshold_c: float | None = None,
            world: tuple[RoofOutline, ...] = ()) -> SurveyResult:
    """The survey of the flight in `path` (LogError naming the problem: not a flight, damaged, or
    no thermal frame in it); with `world`, the roofs found against the world's."""
    return map_flight(read_flight(path), warm_threshold_c, world)


def map_flight(log: FlightLog, warm_threshold_c: float | None = None,
               world: tuple[RoofOutline, ...] = ()) -> SurveyResult:
    """`map_log` of a flight already read."""
    return map_flights([log], warm_threshold_c, world)


def map_logs(paths: list[Path], warm_threshold_c: float | None = None,
             world: tuple[RoofOutline, ...] = ()) -> SurveyResult:
    """One map of the flights in `paths` (a fleet survey's parts, or any flights over one place)."""
    return map_flights([read_flight(path) for path in paths], warm_threshold_c, world)


def map_flights(logs: list[FlightLog], warm_threshold_c: float | None = None,
                world: tuple[RoofOutline, ...] = ()) -> SurveyResult:
    """`map_logs` of flights already read."""
    mapper = _mapper(logs)
    for log in logs:
        _feed(log.path, mapper, str(log.path) if len(logs) > 1 else "")
    if mapper.frames_placed == 0:
        names = ", ".join(str(log.path) for log in logs)
        raise LogError(f"{names}: no thermal frames to map ({mapper.frames_unplaced} with no pose near them): "
                       "the vehicle flew without its thermal camera, or the log holds none")
    roofs = mapper.roofs(warm_threshold_c)
    xs, ys = mapper.grid.centres()
    coverage = surveyed = None
    inside = None
    surveys = [s for log in logs if log.mission is not None for s in log.mission.surveys]
    if surveys:
        inside = np.zeros(mapper.grid.shape, bool)
        for s in surveys:
            inside |= covers(s.polygon, xs, ys)
        surveyed = round(float(inside.sum() * mapper.grid.cell_area_m2), 2)
        coverage = round(100.0 * float((np.isfinite(mapper.thermal.mean_c()) & inside).sum() / inside.sum()), 1)
    matches = against_world(roofs, mapper.grid, [(r.name, r.corners) for r in world], inside) if world else []
    return SurveyResult(logs[0], mapper, roofs, coverage, surveyed, matches, logs)


def products(result: SurveyResult) -> dict[str, bytes]:
    """The files a survey gives, by name."""
    m = result.mapper
    names = {x.found: x.name for x in result.matches if x.found is not None and x.name}
    return {
        "thermal_map.png": map_png(m.thermal.mean_c(), result.roofs, "C", m.grid, names),
        "height_map.png": map_png(m.heights.filled(m.within_m)[0], result.roofs, "m", m.grid, names),
        "roofs.csv": roof_table_csv(result.roofs.roofs, result.matches).encode(),
        "survey.json": json.dumps(result.summary(), indent=1).encode(),
    }


@functools.lru_cache(maxsize=4)
def _cached(path: Path, _stat: tuple[int, int], warm_threshold_c: float | None,
            world: tuple[RoofOutline, ...]) -> dict[str, bytes]:
    return products(map_log(path, warm_threshold_c, world))


def log_products(path: Path, warm_threshold_c: float | None = None,
                 world: tuple[RoofOutline, ...] = ()) -> dict[str, bytes]:
    """`products(map_log(...))`, kept for the last few logs asked for (a file that changed is mapped
    again): the API's survey of a log is asked for once per format."""
    st = path.stat()
    return _cached(path, (st.st_mtime_ns, st.st_size), warm_threshold_c, world)


def write_products(result: SurveyResult, out_dir: Path) -> list[Path]:
    """The products into `out_dir` (made if missing); LogError, with nothing written, if any of
    them is there already."""
    there = [out_dir / name for name in FILES if (out_dir / name).exists()]
    if there:
        raise LogError(f"{there[0]} exists already: nothing was overwritten (choose another -o DIR)")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in products(result).items():
        tmp = out_dir / f".{name}.part"
        tmp.write_bytes(data)
        tmp.replace(out_dir / name)
        written.append(out_dir / name)
    return written
