"""Surveys flown in lockstep, side by side in one batch, each over its own world: each vehicle's
camera frames and estimated poses fed to its own `SurveyMapper` as the link would feed them (the
thermal campaign, no sockets)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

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
from protocols.world import World

POSE_EVERY = 10  # ticks between the poses the mapper is given (the height map at 10 Hz)


@dataclass
class SurveyRun:
    run: MissionRun
    mapper: SurveyMapper


def fly_surveys(missions: Sequence[Mission], worlds: Sequence[World], seed: int = 0, wind: WindConfig | None = None,
                progress: Callable[[float], None] | None = None, params: FlightParams | None = None) -> list[SurveyRun]:
    """Vehicle i surveys `worlds[i]` with `missions[i]`, all in one batch, each over its own
    terrain with its own camera and mapper (a campaign flies different blocks side by side)."""
    mappers = [SurveyMapper.for_mission(m) for m in missions]
    if any(m is None for m in mappers):
        raise ValueError("a mission has no survey")
    grounds = Terrains([terrain(w) for w in worlds])
    cameras = [ThermalCamera(np.random.default_rng([seed + i, 90640])) for i in range(len(missions))]
    every = round(1.0 / (ThermalCameraParams().rate_hz * DT))
    ticks = [0]

    def tick(plant: Plant, core: FlightCore, flying: np.ndarray) -> None:
        ticks[0] += 1
        s, t_ns = core.state, round(plant.t * 1e9)
        for i in map(int, np.flatnonzero(flying)):
            mapper = mappers[i]
            assert mapper is not None
            if ticks[0] % POSE_EVERY == 0:
                mapper.pose(t_ns, float(s.x[i]), float(s.y[i]), float(s.z[i]), float(s.yaw[i]),
                            float(plant.sensors.zrange_mm[i]) / 1000.0)
            if ticks[0] % every == 0 and plant.pos[i, 2] > 0.2:
                mapper.frame(t_ns, cameras[i].capture(plant.pos[i], float(plant.psi[i]), grounds.of(i), plant.t))

    runs = fly_missions(missions, seed=seed, wind=wind, terrain=grounds, on_tick=tick, progress=progress,
                        timeout_s=1800.0, params=params)
    return [SurveyRun(run, mapper) for run, mapper in zip(runs, mappers, strict=True) if mapper is not None]
