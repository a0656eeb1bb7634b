"""What the flight core is asked to do: one vehicle's command, written into the batch setpoints.

The live control loop, the mission executor and the lockstep campaigns all speak this one type,
so a mission flies the same whether a radio or a simulator is on the other side.
"""

from __future__ import annotations

from dataclasses import dataclass

from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Command:
    """From the next tick on: fly `mode` to `target` (m; z a separation when `follow_terrain`)."""

    mode: Mode
    target: Vec3 = (0.0, 0.0, 0.0)
    yaw_rad: float | None = 0.0  # None: free heading
    speed_mps: float = 0.4
    duty_cap: float = 1.0
    follow_terrain: bool = False
    recovery: Vec3 | None = None  # None leaves the recovery point as it was
    restart: bool = False  # start the setpoint afresh from where the vehicle is (after a float)
    recover_spin: bool = True  # a rotor-fault recovery spins (else the heading-held blimp); set with `recovery`


def apply_command(core: FlightCore, i: int, cmd: Command) -> None:
    """Write vehicle i's setpoints."""
    sp = core.setpoints
    sp.mode[i] = cmd.mode
    sp.target[i] = cmd.target
    sp.heading_free[i] = cmd.yaw_rad is None
    sp.yaw[i] = 0.0 if cmd.yaw_rad is None else cmd.yaw_rad
    sp.speed[i] = cmd.speed_mps
    sp.duty_cap[i] = cmd.duty_cap
    sp.follow_terrain[i] = cmd.follow_terrain
    if cmd.recovery is not None:
        sp.recovery[i] = cmd.recovery
        sp.recover_spin[i] = cmd.recover_spin
    if cmd.restart:
        core.restart(i)
