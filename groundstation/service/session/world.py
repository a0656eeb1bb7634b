"""The emulated vehicle's world, for tests and drills through the API: a motor fault (sent over the
radio, as a real fault would show), a gust, an obstacle, a link cut, a person for the front camera,
and the simulator's truth.
A real vehicle refuses all of it."""

from __future__ import annotations

import time

from groundstation.adapters.link.emulator import Emulator, EmulatorError
from groundstation.adapters.link.errors import LinkError
from groundstation.core.state_table import CommandRefused
from groundstation.service.session.machine import Machine
from protocols import control_lines as injections
from protocols.states import EventKind
from protocols.status import TerrainBox


def _m(v: float) -> str:
    return f"{round(v, 2) + 0.0:.2f}"  # (+ 0.0: never "-0.00")


def described(what: injections.Injection) -> str:
    """An injection in plain words, units named (the session event the pilot reads)."""
    if isinstance(what, injections.MotorFault):
        return f"injected motor {what.motor} fault: {100 * what.health:.0f} % of its thrust left"
    if isinstance(what, injections.Gust):
        return (f"injected gust of {what.vx_mps:.1f} m/s along x and {what.vy_mps:.1f} m/s along y "
                f"for {what.duration_s:g} s")
    if isinstance(what, injections.Obstacle):
        warm = "" if what.temp_c is None else f" at {what.temp_c:g} °C"
        return (f"injected obstacle {what.x_max - what.x_min:.2f} m x {what.y_max - what.y_min:.2f} m, "
                f"{what.top_m:.2f} m high, centred at ({_m((what.x_min + what.x_max) / 2)}, "
                f"{_m((what.y_min + what.y_max) / 2)}) m{warm}, for {what.duration_s:g} s")
    if isinstance(what, injections.Walker):
        how = (f"walking {what.length_m:g} m at {what.speed_mps:g} m/s heading {what.heading_deg:g}°"
               if what.speed_mps > 0 else f"standing, facing {what.heading_deg:g}°")
        return f"person {what.person_id} put at ({_m(what.x)}, {_m(what.y)}) m, {how}"
    return f"injected link cut of {what.seconds:g} s"


class World:
    """`session.world`: the roofs of the world the station was given, what is injected into the
    emulated world, and the obstacles standing now."""

    def __init__(self, machine: Machine) -> None:
        self.s = machine
        self._terrain: list[tuple[injections.Obstacle, float]] = []  # injected obstacles and when (monotonic s) they go

    def _emulated(self) -> Emulator:
        if self.s.emulator is None:
            raise CommandRefused("fault injection works on the emulated vehicle only (serve --link sim)")
        return self.s.emulator

    def inject(self, what: injections.Injection) -> None:
        """Emulated vehicle only: a motor fault (over the radio), a gust, an obstacle, a link cut."""
        emu = self._emulated()
        if isinstance(what, injections.Walker) and self.s.camera_uri is None:
            raise CommandRefused("the emulated vehicle carries no front camera to see a person (serve --sim-camera on)")
        try:
            if isinstance(what, injections.MotorFault):
                self.s.link.inject_fault(what.motor, what.health)
            else:
                emu.send(what)
        except (LinkError, EmulatorError) as exc:
            raise CommandRefused(str(exc), 503) from None
        if isinstance(what, injections.Obstacle):
            with self.s.lock:
                self._terrain.append((what, time.monotonic() + what.duration_s))
        kind = EventKind.INJECT if isinstance(what, injections.Walker) else EventKind.FAULT
        self.s.note(described(what), "pilot", kind)

    def truth(self) -> injections.SimTruth:
        try:
            return self._emulated().truth()
        except EmulatorError as exc:
            raise CommandRefused(str(exc), 503) from None

    def known_terrain(self) -> tuple[TerrainBox, ...]:
        """The injected obstacles still standing, each with the seconds it has left."""
        now = time.monotonic()
        self._terrain = [(o, until) for o, until in self._terrain if until > now]
        return tuple(TerrainBox((o.x_min, o.y_min, 0.0), (o.x_max, o.y_max, o.top_m), o.temp_c,
                                round(until - now, 1)) for o, until in self._terrain)
