"""The mission executor: climbs to the first waypoint's height, then flies the mission's route in
order (reach within the acceptance radius, hold, next), with pause, resume and skip.

Over a survey it holds the separation (ToF) rather than the height, as the paper does, and where
a roof's edge steps the separation it creeps until the separation is back: a frame taken while
the height settles would image the roof at another scale.

It turns the estimated position into the next Command; the session decides what happens after
the last waypoint and when the executor runs at all.
"""

from __future__ import annotations

import math

from groundstation.core.flight.command import Command
from groundstation.core.flight.controller import Mode
from groundstation.core.mission.model import Mission
from protocols.states import MissionState

M = MissionState

Vec3 = tuple[float, float, float]
STEP_M = 0.15  # a separation this far off its target is a step (a roof's edge) still settling
CREEP = 0.2  # the share of its speed a leg keeps while a step settles


class MissionExecutor:
    def __init__(self, mission: Mission, mission_id: str | None, start: Vec3) -> None:
        self.mission = mission
        self.mission_id = mission_id
        self.waypoints = mission.route()
        self.leg = 0
        self.phase: MissionState = M.CLIMBING
        self._resume_phase: MissionState = M.FLYING
        self._start = start
        self._hold_since: float | None = None
        self.reached: dict[int, float] = {}  # waypoint index -> error on first arrival (m)
        self.skipped: list[int] = []

    @property
    def done(self) -> bool:
        return self.phase == M.DONE

    def target(self) -> Vec3 | None:
        if self.done:
            return None
        if self.phase == M.CLIMBING:
            return (self._start[0], self._start[1], self.waypoints[0].z)
        w = self.waypoints[self.leg]
        return (w.x, w.y, w.z)

    def pause(self) -> None:
        if self.phase not in (M.PAUSED, M.DONE):
            self._resume_phase, self.phase = self.phase, M.PAUSED
            self._hold_since = None

    def resume(self) -> None:
        if self.phase == M.PAUSED:
            self.phase = M.FLYING if self._resume_phase == M.HOLDING else self._resume_phase

    def skip(self) -> None:
        """On to the next waypoint (the one flown to is not counted as reached)."""
        if self.done:
            return
        if self.phase == M.CLIMBING:
            self.phase = M.FLYING
        else:
            if self.leg not in self.reached:  # cutting a hold short is not skipping the waypoint
                self.skipped.append(self.leg)
            self._advance()

    def _advance(self) -> None:
        self.leg += 1
        self._hold_since = None
        self.phase = (
            M.DONE if self.leg >= len(self.waypoints) else (M.FLYING if self.phase != M.PAUSED else M.PAUSED)
        )

    def tick(self, t_s: float, pos: Vec3, sep_m: float | None = None) -> tuple[Command | None, str | None]:
        """The command for now, and the name of an event that just happened ("reached N"). `sep_m`,
        the separation above what is below, is what a terrain-following waypoint's z is held as."""
        target = self.target()
        if target is None or self.phase == M.PAUSED:
            return None, None
        w = self.waypoints[self.leg]
        if w.follow_terrain and sep_m is not None:
            pos = (pos[0], pos[1], sep_m)
        err = math.dist(pos, target)
        event = None
        r = self.mission.acceptance_radius_m
        if self.phase == M.CLIMBING and abs(pos[2] - target[2]) < r:
            self.phase = M.FLYING
            target = (w.x, w.y, w.z)
            err = math.dist(pos, target)
        if self.phase == M.FLYING and err < r:
            self.phase, self._hold_since = M.HOLDING, t_s
            if self.leg not in self.reached:  # (back at it after a pause: no second arrival)
                self.reached[self.leg] = round(err, 3)
                event = f"reached waypoint {self.leg + 1}"
        if self.phase == M.HOLDING and self._hold_since is not None and t_s - self._hold_since >= w.hold_s:
            self._advance()
            if self.done:
                return None, event
            w = self.waypoints[self.leg]
            target = (w.x, w.y, w.z)
        heading = None if w.heading_deg is None else math.radians(w.heading_deg)
        settling = w.follow_terrain and sep_m is not None and abs(sep_m - w.z) > STEP_M
        cmd = Command(
            Mode.GOTO,
            target,
            yaw_rad=heading,
            speed_mps=w.speed_mps * (CREEP if settling else 1.0),
            duty_cap=w.duty_cap_pct / 100.0,
            follow_terrain=w.follow_terrain,
        )
        return cmd, event

    def distance_m(self, pos: Vec3) -> float | None:
        target = self.target()
        return None if target is None else round(math.dist(pos, target), 3)
