"""Lockstep runs of the simulated plant against the flight core, no sockets: the one place where
the world and the ground station's flight core meet (campaigns, the benchmark, the demo)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from firmware_bridge.plant import Plant
from firmware_bridge.terrain import Terrain, Terrains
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
    """One vehicle flies `mission` (`fly_missions` of one): `on_event(event, true_position)`
    hears each waypoint reached; `on_tick(plant, core)` sees every tick once the core has stepped."""
    (run,) = fly_missions(
        [mission], seed=seed, wind=wind, profile=profile, timeout_s=timeout_s, progress=progress, terrain=terrain,
        on_event=None if on_event is None else (lambda _i, event, pos: on_event(event, pos)),
        on_tick=None if on_tick is None else (lambda plant, core, _flying: on_tick(plant, core)), params=params)
    return run


class _Missions:
    """Each vehicle's executor and where its run stands; what its run says is taken at its
    touchdown (the batch flies on without it)."""

    def __init__(self, missions: Sequence[Mission]) -> None:
        n = len(missions)
        self.executors = [MissionExecutor(m, None, (0.0, 0.0, 0.0)) for m in missions]
        self.landing, self.flying = np.zeros(n, bool), np.ones(n, bool)
        self.t_land: list[float | None] = [None] * n
        self.faults: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        self.battery_v, self.used_mAh, self.touchdown_mps = np.zeros(n), np.zeros(n), np.zeros(n)

    def tick(self, t: float, plant: Plant, core: FlightCore,
             on_event: Callable[[int, str, np.ndarray], None] | None) -> None:
        """The executors of the vehicles still flying, on the estimate; a touchdown ends a run."""
        s = core.state
        for i in map(int, np.flatnonzero(self.flying)):
            pos = (float(s.x[i]), float(s.y[i]), float(s.z[i]))
            if not self.landing[i]:
                ex = self.executors[i]
                cmd, event = ex.tick(t, pos, float(s.sep[i]))
                if event is not None and on_event is not None:
                    on_event(i, event, plant.pos[i].copy())
                if cmd is not None:
                    apply_command(core, i, cmd)
                if ex.done:
                    self.landing[i] = True
                    apply_command(core, i, Command(Mode.DESCEND, pos, yaw_rad=float(s.yaw[i])))
            elif plant.on_ground[i] and not core.controller.motors_on[i]:
                self.flying[i] = False
                self.take(i, t, plant, core)

    def take(self, i: int, t: float | None, plant: Plant, core: FlightCore) -> None:
        f = core.faults
        self.t_land[i] = t
        self.faults[i] = [(int(f.motor[i]) + 1, float(f.t_detect[i]))] if f.detected[i] else []
        self.battery_v[i] = plant.battery.voltage_v[i]
        self.used_mAh[i] = plant.battery.used_ah[i] * 1000.0
        self.touchdown_mps[i] = plant.touchdown_speed_mps[i]

    def runs(self, t_end: float, t_start: float | None, motor_as: np.ndarray, base_a: float) -> list[MissionRun]:
        out = []
        for i, ex in enumerate(self.executors):
            t_land = self.t_land[i]
            flight_s = (t_land or t_end) - (t_start or 0.0)
            out.append(MissionRun(flight_s, (motor_as[i] + base_a * flight_s) / 3.6, t_land is not None,
                                  dict(ex.reached), self.faults[i], float(self.battery_v[i]),
                                  float(self.used_mAh[i]), float(self.touchdown_mps[i])))
        return out


def fly_missions(missions: Sequence[Mission], *, seed: int = 0, wind: WindConfig | None = None,
                 profile: EnergyProfile | None = None, timeout_s: float = 400.0,
                 on_event: Callable[[int, str, np.ndarray], None] | None = None,
                 progress: Callable[[float], None] | None = None, terrain: Terrain | Terrains | None = None,
                 on_tick: Callable[[Plant, FlightCore, np.ndarray], None] | None = None,
                 params: FlightParams | None = None,
                 homes: Sequence[tuple[float, float]] | None = None,
                 calibrate_s: float = CALIBRATE_S) -> list[MissionRun]:
    """A batch of vehicles, vehicle i flying `missions[i]` through the service's own executor
    (one each): calibrate at rest, climb, the waypoints, then descend where it is, over `terrain`
    (one for all, or `Terrains`, one each; none by default), the flight core on `params`.
    `on_event(i, event, true_position)` hears each waypoint reached; `on_tick(plant, core, flying)`
    sees every tick once the core has stepped, `flying` the vehicles not yet down. A vehicle's run
    ends at its touchdown (or the timeout); the batch flies until the last is down. `homes`: where
    each is set down (the origin by default), its estimate starting there as the station's does;
    `calibrate_s`: how long they sit there first, learning their gyros' and accelerometers' biases."""
    profile = profile or EnergyProfile()
    n = len(missions)
    start = None if homes is None else np.array([(x, y, 0.0) for x, y in homes])
    plant = Plant(n, seed=seed, wind=wind, terrain=terrain, start_pos=start)
    core = FlightCore(n, seed=seed, params=params)
    for i, (x, y) in enumerate(homes or ()):
        core.start_at(i, x, y)
    fleet = _Missions(missions)
    pwm = np.zeros((n, 4))
    t_start: float | None = None
    motor_as = np.zeros(n)
    steps = int(timeout_s / DT)
    for k in range(steps):
        sample = plant.step(pwm, DT)
        if plant.t >= calibrate_s:
            t_start = plant.t if t_start is None else t_start
            fleet.tick(plant.t, plant, core, on_event)
            if not fleet.flying.any():
                break
        pwm = core.step(sample)
        if on_tick is not None:
            on_tick(plant, core, fleet.flying)
        if t_start is not None:
            for i in map(int, np.flatnonzero(fleet.flying)):
                motor_as[i] += motor_current_a(pwm[i], profile) * DT
        if progress is not None and k % 100 == 0:
            progress(k / steps)
    for i in map(int, np.flatnonzero(fleet.flying)):  # (the timeout: as they are at the end)
        fleet.take(i, None, plant, core)
    return fleet.runs(plant.t, t_start, motor_as, profile.base_current_a)


def compile_kernels() -> None:
    """Compile (or load from numba's cache) every kernel of the plant and the flight core, as a
    hover of a few seconds with a motor lost and a descent exercises them: `make` runs this once
    before the programs and the tests start, so that no two processes compile the same kernels at
    once and no station's first tick waits for a compiler. The front camera's renderer too (the
    emulated AI-deck's first frame, the tracking campaign's), a box in its view."""
    from firmware_bridge.front_camera import FrontCamera
    from firmware_bridge.plant import FaultPlan
    from firmware_bridge.terrain import Box
    from groundstation.programs.lockstep.scenario import take_off_at

    FrontCamera().render((0.0, 0.0, 1.0), 0.0, 0.0, boxes=[Box(2.0, 2.5, -1.0, 1.0, 0.5)])
    for spin in (True, False):
        plant = Plant(1, faults=FaultPlan(np.zeros(1, int), np.full(1, 6.0), np.zeros(1)))
        core = FlightCore(1, shadows=("paper",))
        core.setpoints.recover_spin[:] = spin
        lockstep(plant, core, 7.0, lambda t, p, c: take_off_at(c, t, 1.0))
