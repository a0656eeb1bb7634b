"""What the session reports of itself: the vehicle's snapshot (the API's `/status`), the flight's
summary, and the control loop's latency."""

from __future__ import annotations

import math
import time

from groundstation.core.state_table import AIRBORNE
from groundstation.service.session.commands import CALIBRATION_TICKS, Commands
from groundstation.service.session.machine import Machine
from groundstation.service.session.world import World
from protocols.status import (
    Box,
    FlightSummary,
    LinkState,
    LoopStats,
    MissionProgress,
    Reached,
    VehicleSnapshot,
)


class Readouts:
    """`session.readouts`: status, flight_summary and loop_stats, read under the session's lock."""

    def __init__(self, machine: Machine, world: World, commands: Commands) -> None:
        self.s, self.world, self.commands = machine, world, commands

    def status(self) -> VehicleSnapshot:
        s = self.s
        with s.lock:
            ex = s.executor
            mission = None if ex is None else MissionProgress(
                ex.mission_id, ex.leg, len(ex.waypoints), ex.phase,
                tuple(Reached(i + 1, e) for i, e in sorted(ex.reached.items())),
                tuple(i + 1 for i in ex.skipped))
            return VehicleSnapshot(
                state=s.state,
                link=LinkState(s.link.connected, s.link.uri or s.cfg.link),
                emulated=s.emulator is not None,
                position_m=tuple(round(v, 3) for v in s.pos),
                yaw_deg=round(math.degrees(s.yaw), 1),
                separation_m=round(s.sep, 3),
                battery=s.battery,
                mission=mission,
                faults=tuple(s.faults),
                geofence=Box(tuple(s.fence.min), tuple(s.fence.max)),
                recovery=tuple(s.recovery),
                calibrated=s.rest_ticks >= CALIBRATION_TICKS or s.state in AIRBORNE,
                flight=self.flight_summary(),
                terrain=self.world.known_terrain(),
                roofs=s.roofs,
                allowed_commands=self.commands.allowed(),
                camera_uri=s.camera_uri,
            )

    def flight_summary(self) -> FlightSummary:
        f, battery = self.s.flight, self.s.battery
        end = f.landed_t or time.monotonic()
        return FlightSummary(
            flight_time_s=None if f.takeoff_t is None else round(end - f.takeoff_t, 1),
            energy_mAh=round(battery.used_mAh - f.used_at_takeoff_mAh, 2),
            predicted_energy_mAh=None if f.predicted is None else f.predicted.energy_mAh,
            predicted_flight_time_s=None if f.predicted is None else f.predicted.flight_time_s,
        )

    def loop_stats(self, window_s: float = 60.0) -> LoopStats:
        loop = self.s.loop
        return loop.latency_stats(window_s) if loop is not None else LoopStats(window_s=window_s)
