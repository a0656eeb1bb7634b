"""A survey flown in lockstep over a world, its camera's frames and its estimated poses fed to the
station's own `SurveyMapper` as the link would feed them (the thermal campaign, no sockets)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from firmware_bridge.plant import Plant
from firmware_bridge.thermal import ThermalCamera, ThermalCameraParams
from firmware_bridge.wind import WindConfig
from firmware_bridge.world import terrain
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.core.mapping.mapper import SurveyMapper
from groundstation.core.mission.model import Mission
from groundstation.programs.lockstep.harness import DT, MissionRun, fly_mission
from protocols.world import World

POSE_EVERY = 10  # ticks between the poses the mapper is given (the height map at 10 Hz)


@dataclass
class SurveyRun:
    run: MissionRun
    mapper: SurveyMapper


def fly_survey(mission: Mission, world: World, seed: int = 0, wind: WindConfig | None = None,
               progress: Callable[[float], None] | None = None, params: FlightParams | None = None) -> SurveyRun:
    mapper = SurveyMapper.for_mission(mission)
    if mapper is None:
        raise ValueError("the mission has no survey")
    ground = terrain(world)
    camera = ThermalCamera(np.random.default_rng([seed, 90640]))
    every = round(1.0 / (ThermalCameraParams().rate_hz * DT))
    ticks = [0]

    def tick(plant: Plant, core: FlightCore) -> None:
        ticks[0] += 1
        s, t_ns = core.state, round(plant.t * 1e9)
        if ticks[0] % POSE_EVERY == 0:
            mapper.pose(t_ns, float(s.x[0]), float(s.y[0]), float(s.z[0]), float(s.yaw[0]),
                        float(plant.sensors.zrange_mm[0]) / 1000.0)
        if ticks[0] % every == 0 and plant.pos[0, 2] > 0.2:
            frame = camera.capture(plant.pos[0], float(plant.psi[0]), ground, plant.t)
            mapper.frame(t_ns, frame)

    run = fly_mission(mission, seed=seed, wind=wind, terrain=ground, on_tick=tick, progress=progress,
                      timeout_s=1800.0, params=params)
    return SurveyRun(run, mapper)
