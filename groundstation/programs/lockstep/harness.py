"""Lockstep runs of the simulated plant against the flight core, no sockets: the one place where
the world and the ground station's flight core meet (campaigns, the benchmark, the demo)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from firmware_bridge.plant import Plant
from firmware_bridge.terrain import Terrain
from firmware_bridge.wind import WindConfig
from groundstation.core.flight.command import Command, apply_command
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.core.mission.energy import EnergyProfile, motor_current_a
from groundstation.core.mission.executor import MissionExecutor
from groundstation.core.mission.model import Mission
from groundstation.programs.lockstep.scenario import CALIBRATE_S

DT = 0.01

Hook = Callable[[float, Plant, FlightCore], None]


def lockstep(plant: Plant, core: FlightCore, duration_s: float, hook: Hook | None = None,
             progress: Callable[[float], None] | None = None) -> None:
    """Step plant and flight core together for `duration_s`; `hook(t, plant, core)` runs each tick
    (missions, disturbances, measurements); `progress(fraction)` about ten times a second of wall."""
    steps = int(round(duration_s / DT))
    pwm = np.zeros((plant.n, 4))
    every = max(1, steps // 200)
    for k in range(steps):
        sample = plant.step(pwm, DT)
        if hook is not None:
            hook(plant.t, plant, core)
        pwm = core.step(sample)
        if progress is not None and k % every == 0:
            progress(k / steps)
    if progress is not None:
        progress(1.0)


@dataclass(frozen=True)
class MissionRun:
    """One mission flown from the floor to touchdown in lockstep."""

    flight_time_s: float  # from the end of the calibration at rest to touchdown (or the timeout)
    energy_mAh: float  # as the station counts it: from the motor commands (mission/energy.py's model)
    landed: bool
    reached: dict[int, float]  # the executor's: waypoint index -> error of the estimate on first arrival (m)
    faults: list[tuple[int, float]]  # (motor 1..4, detection time) the fault monitor latched
    battery_v: float  # the truth from here on: the cell's voltage at the end
    used_mAh: float  # what the cell gave, calibration included
    touchdown_mps: float  # hardest ground contact


def fly_mission(mission: Mission, *, seed: int = 0, wind: WindConfig | None = None,
                profile: EnergyProfile | None = None, timeout_s: float = 400.0,
                on_event: Callable[[str, np.ndarray], None] | None = None,
                progress: Callable[[float], None] | None = None, terrain: Terrain | None = None,
                on_tick: Callable[[Plant, FlightCore], None] | None = None,
                params: FlightParams | None = None) -> MissionRun:
    """One vehicle flies `mission` through the service's own executor: calibrate at rest, climb,
    the waypoints, then descend where it is. `on_event(event, true_position)` hears each
    waypoint reached; `on_tick(plant, core)` sees every tick once the core has stepped, over
    `terrain` (the floor's boxes and roofs; none by default), the flight core on `params`."""
    profile = profile or EnergyProfile()
    plant, core = Plant(1, seed=seed, wind=wind, terrain=terrain), FlightCore(1, seed=seed, params=params)
    ex = MissionExecutor(mission, None, (0.0, 0.0, 0.0))
    pwm = np.zeros((1, 4))
    t_start = t_land = None
    motor_as = 0.0
    landing = False
    steps = int(timeout_s / DT)
    for k in range(steps):
        sample = plant.step(pwm, DT)
        t, s = plant.t, core.state
        pos = (float(s.x[0]), float(s.y[0]), float(s.z[0]))
        if t >= CALIBRATE_S:
            if t_start is None:
                t_start = t
            if not landing:
                cmd, event = ex.tick(t, pos, float(s.sep[0]))
                if event is not None and on_event is not None:
                    on_event(event, plant.pos[0].copy())
                if cmd is not None:
                    apply_command(core, 0, cmd)
                if ex.done:
                    landing = True
                    apply_command(core, 0, Command(Mode.DESCEND, pos, yaw_rad=float(s.yaw[0])))
            elif plant.on_ground[0] and not core.controller.motors_on[0]:
                t_land = t
                break
        pwm = core.step(sample)
        if on_tick is not None:
            on_tick(plant, core)
        if t_start is not None:
            motor_as += motor_current_a(pwm[0], profile) * DT
        if progress is not None and k % 100 == 0:
            progress(k / steps)
    flight_s = (t_land or plant.t) - (t_start or 0.0)
    f = core.faults
    return MissionRun(
        flight_s,
        (motor_as + profile.base_current_a * flight_s) / 3.6,
        t_land is not None,
        dict(ex.reached),
        [(int(f.motor[0]) + 1, float(f.t_detect[0]))] if f.detected[0] else [],
        float(plant.battery.voltage_v[0]),
        float(plant.battery.used_ah[0] * 1000.0),
        float(plant.touchdown_speed_mps[0]),
    )


def compile_kernels() -> None:
    """Compile (or load from numba's cache) every kernel of the plant and the flight core, as a
    hover of a few seconds with a motor lost and a descent exercises them: `make` runs this once
    before the programs and the tests start, so that no two processes compile the same kernels at
    once and no station's first tick waits for a compiler."""
    from firmware_bridge.plant import FaultPlan
    from groundstation.programs.lockstep.scenario import take_off_at

    for spin in (True, False):
        plant = Plant(1, faults=FaultPlan(np.zeros(1, int), np.full(1, 6.0), np.zeros(1)))
        core = FlightCore(1, shadows=("paper",))
        core.setpoints.recover_spin[:] = spin
        lockstep(plant, core, 7.0, lambda t, p, c: take_off_at(c, t, 1.0))
