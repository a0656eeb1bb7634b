"""Surveys flown in lockstep, side by side in one batch, each over its own world: each vehicle's
camera frames and estimated poses fed to its own `SurveyMapper` as the link would feed them (the
thermal campaign, no sockets). A frame is what the station gets over the radio: the MLX90640's two
subpages, the chessboard's halves measured an eighth of a second apart while the vehicle moves,
sent in the app's 8-bit codes (`protocols.appchannel`'s own codec, both ways)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from firmware_bridge.mlx90640 import pixel_pattern
from firmware_bridge.plant import Plant
from firmware_bridge.terrain import Terrains
from firmware_bridge.thermal import ThermalCamera, ThermalCameraParams
from firmware_bridge.wind import WindConfig
from firmware_bridge.world import terrain
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.core.mapping.mapper import SurveyMapper
from groundstation.core.mission.model import Mission
from groundstation.programs.lockstep.harness import DT, MissionRun, fly_missions
from protocols.appchannel import ThermalReassembler, thermal_chunks
from protocols.world import World

POSE_EVERY = 10  # ticks between the poses the mapper is given (the height map at 10 Hz)
# A survey's vehicles sit on their pads this long before take-off (as while a survey is planned
# and sent): their gyros' biases learnt over 15 s, not 1 s, leave 0.4 deg of heading at the end
# of a 200 s survey, not 2.4 deg, and the map is not turned by it.
SURVEY_CALIBRATE_S = 15.0


@dataclass
class SurveyRun:
    run: MissionRun
    mapper: SurveyMapper


def fly_surveys(missions: Sequence[Mission], worlds: Sequence[World], seed: int = 0, wind: WindConfig | None = None,
                progress: Callable[[float], None] | None = None, params: FlightParams | None = None,
                mappers: Sequence[SurveyMapper] | None = None,
                homes: Sequence[tuple[float, float]] | None = None) -> list[SurveyRun]:
    """Vehicle i surveys `worlds[i]` with `missions[i]`, all in one batch, each over its own
    terrain with its own camera and mapper (a campaign flies different blocks side by side), set
    down at `homes[i]`. `mappers`: vehicle i's frames into `mappers[i]` instead, as vehicle i's
    (a fleet survey's parts into one map)."""
    own = [SurveyMapper.for_mission(m) for m in missions] if mappers is None else list(mappers)
    if any(m is None for m in own):
        raise ValueError("a mission has no survey")
    mappers = [m for m in own if m is not None]
    source = [str(i) for i in range(len(missions))]  # (each vehicle's poses its own, in a map shared or not)
    grounds = Terrains([terrain(w) for w in worlds])
    cameras = [ThermalCamera(np.random.default_rng([seed + i, 90640])) for i in range(len(missions))]
    every = round(1.0 / (2.0 * ThermalCameraParams().rate_hz * DT))  # (ticks a subpage: two a frame)
    ticks = [0]
    halves = pixel_pattern(chess=True).astype(bool)  # the part's default mode: the subpage of each pixel
    pending: list[np.ndarray | None] = [None] * len(missions)  # each vehicle's first subpage, measured
    radios = [ThermalReassembler() for _ in missions]

    def tick(plant: Plant, core: FlightCore, flying: np.ndarray) -> None:
        ticks[0] += 1
        s, t_ns = core.state, round(plant.t * 1e9)
        for i in map(int, np.flatnonzero(flying)):
            mapper = mappers[i]
            if ticks[0] % POSE_EVERY == 0:
                mapper.pose(t_ns, float(s.x[i]), float(s.y[i]), float(s.z[i]), float(s.yaw[i]),
                            float(plant.sensors.zrange_mm[i]) / 1000.0, source[i])
            if ticks[0] % every == 0 and plant.pos[i, 2] > 0.2:
                scene = cameras[i].capture(plant.pos[i], float(plant.psi[i]), grounds.of(i), plant.t)
                first = pending[i]
                if first is None:
                    pending[i] = scene
                    continue
                pending[i] = None
                frame = np.where(halves, scene, first)  # subpage 1 now, subpage 0 as it was measured before
                sent = [radios[i].feed(c) for c in thermal_chunks(ticks[0], frame)][-1]
                assert sent is not None
                mapper.frame(t_ns, sent[1], source[i])

    runs = fly_missions(missions, seed=seed, wind=wind, terrain=grounds, on_tick=tick, progress=progress,
                        timeout_s=1800.0, params=params, homes=homes, calibrate_s=SURVEY_CALIBRATE_S)
    return [SurveyRun(run, mapper) for run, mapper in zip(runs, mappers, strict=True)]
