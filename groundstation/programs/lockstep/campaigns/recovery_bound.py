"""`campaign recovery-bound`: the `faults` campaign's fault flights flown spinning (as `faults` flies
them), as the paper's heading-held blimp, and as that blimp with instant, free turns (set by the
simulator): what turning costs a three-motor vehicle."""

from __future__ import annotations

from typing import Any

import numpy as np

from firmware_bridge.plant import FaultPlan, Plant
from groundstation.core.flight.allocation import recovery_motors
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.nominal import MOTOR_DIRECTIONS
from groundstation.core.flight.params import FlightParams
from groundstation.programs.lockstep.campaigns.common import HOVER_HEIGHT_M, gusty
from groundstation.programs.lockstep.campaigns.faults import (
    FAULT_FLIGHT_S,
    RECOVERY_POINT,
    Landings,
    detector_figures,
    fault_flights,
    fault_scenario,
)
from groundstation.programs.lockstep.engine import Engine, Task
from groundstation.programs.lockstep.harness import lockstep
from groundstation.programs.lockstep.scenario import Patrol, take_off_at


def run(n: int = 100, seed: int = 0, wind_mps: float = 2.0, engine: Engine | None = None,
        params: FlightParams | None = None) -> dict:
    """How much of the recovery shortfall of the paper's heading-held blimp is the cost of turning,
    and how the spinning recovery compares: the `faults` campaign's fault flights flown spinning
    (as `faults` flies them), as the blimp, and as the blimp with instant, free turns.

    In the free-turn copy the harness, not the controller, sets the heading each tick: B (the motor
    opposite the isolated one) along the steady force the controller's own heading loop asks for,
    with no yaw rate, and the estimator's heading moved by the same angle. Everything else is the
    controller's, from its sensors. It is an experiment on the limit of the heading-held strategy,
    not a way to fly: what it misses is out of reach of any heading law with this guidance.
    """
    tasks: list[Task[Any]] = [
        Task(_spinning_and_free, (n, seed, wind_mps, params), 2 * n, "the spinning and free-turn flights"),
        Task(fault_flights, (n, seed, wind_mps, "beavis", False, params), 2 * n, "the blimp's flights")]
    ok, blimp_flights = (engine or Engine()).map(tasks)
    blimp = detector_figures(blimp_flights)
    as_flown, free = ok[:n], ok[n:]
    hover = fault_scenario(n, seed)[3][:n]

    def share(x: np.ndarray) -> float | None:
        return round(float(x.mean()), 4) if x.size else None

    return {
        "n": n, "seed": seed, "wind_mps": wind_mps,
        "recovered_fraction": share(as_flown),
        "blimp_recovered_fraction": blimp["recovered_fraction"],
        "free_turn_recovered_fraction": share(free),
        "free_turn_hover_recovered_fraction": share(free[hover]),
        "free_turn_patrol_recovered_fraction": share(free[~hover]),
        "recovered_means": "spinning, as `campaign faults` flies them (the same flights, the same figure)",
        "blimp_means": "the paper's blimp: B's heading held along the force it needs, turning when that leaves "
                       "the cone",
        "free_turn_means": ("the blimp with the heading set each tick to where its heading loop wants it, at no cost "
                            "in push or time; an upper bound for any heading law on this guidance"),
    }


def _spinning_and_free(n: int, seed: int, wind_mps: float, params: FlightParams | None) -> np.ndarray:
    """The fault flights flown spinning, then again as the blimp with free turns: recovered or not."""
    _, motor, t_fault, hover, wp = (np.concatenate([a[:n], a[:n]]) for a in fault_scenario(n, seed))
    total = 2 * n
    plant = Plant(total, seed=seed + 1, wind=gusty(wind_mps), faults=FaultPlan(motor, t_fault, np.zeros(total)))
    core = FlightCore(total, seed=seed + 2, params=params)
    core.setpoints.recovery[:] = RECOVERY_POINT
    free_turns = np.arange(total) >= n  # the first n spin, the rest fly the blimp with free turns
    core.setpoints.recover_spin[:] = ~free_turns
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    landings = Landings(total)

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        recovering = c.setpoints.mode == Mode.RECOVER
        landings.tick(p, recovering)
        turn = free_turns & recovering
        if turn.any():
            _turn_for_free(p, c, turn)

    lockstep(plant, core, FAULT_FLIGHT_S, hook)
    st = core.faults
    ok: np.ndarray = st.detected & (st.t_detect >= t_fault) & (st.motor == motor) & landings.judge(plant)["ok"]
    return ok


def _turn_for_free(p: Plant, c: FlightCore, turn: np.ndarray) -> None:
    """The vehicles in `turn` face at once where their heading loop wants B (the motor opposite the
    isolated one), with no yaw rate; their estimated heading moves by the same angle."""
    ref = c.controller.recover_ref[turn]
    _, ib, _ = recovery_motors(c.faults.motor[turn])
    want = np.arctan2(ref[:, 1], ref[:, 0]) - np.arctan2(MOTOR_DIRECTIONS[ib, 1], MOTOR_DIRECTIONS[ib, 0])
    c.estimator.s.yaw[turn] += want - p.psi[turn]
    p.psi[turn] = want
    p.wz[turn] = 0.0
    p.cos_psi, p.sin_psi = np.cos(p.psi), np.sin(p.psi)
