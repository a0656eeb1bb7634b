"""The Commands pane: the vehicle's state and mission progress, the pre-flight checklist, and the
pilot's commands (the table's rows with a button, `protocols.commands`), each enabled only while
the session's state table allows it (the API's `allowed_commands`), the likely next one in green.
A row with a confirmation (Arm, Take off, Start mission, Land, Disarm) asks for it as
QGroundControl's slider does, dragged all the way, which no stray click gives; the EMERGENCY STOP
at the top of the page never asks."""

from __future__ import annotations

import asyncio
import time
import traceback
from collections.abc import Callable
from functools import partial
from typing import Any

import viser

from groundstation.service.ui.client import Refused
from groundstation.service.ui.cockpit import Cockpit, Now, set_value
from groundstation.service.ui.editor import MissionEditor
from protocols.commands import ARM, COMMANDS, START_MISSION, TAKEOFF, CommandSpec
from protocols.status import Preflight, VehicleSnapshot

ASK_S = 15.0  # a confirmation left this long untouched (asked, or last slid) lapses
SLID = 100  # the slider's end: the confirmation
TRAVEL_STEPS = 2  # values on the way there first (a drag sends several, viser throttling them; a click one)


def buttons() -> tuple[CommandSpec, ...]:
    """The table's rows with a button here, in its order."""
    return tuple(c for c in COMMANDS.values() if c.button is not None)


def likely_next(state: str, allowed: set[str], mission_id: str | None) -> str | None:
    """The command a pilot most likely gives next in `state` (the one shown in green)."""
    wanted = {"disarmed": "arm", "landed": "arm", "emergency_stopped": "arm",
              "armed": "start_mission" if mission_id is not None else "takeoff",
              "holding": "resume" if "resume" in allowed else "start_mission" if mission_id is not None else "land"}
    command = wanted.get(state)
    return command if command in allowed else None


def checklist(p: Preflight) -> str:
    """The checklist as lines, each green or red with why (an advisory item orange)."""
    def line(name: str, ok: bool, required: bool, detail: str) -> str:
        colour, mark = ("green", "✔") if ok else ("red", "✘") if required else ("orange", "!")
        return f"<span style='color:{colour}'>{mark} **{name.replace('_', ' ')}**</span> {detail}"

    verdict = "ready to arm" if p.ready else "<span style='color:red'>**not ready to arm**</span>"
    return "  \n".join([verdict, *(line(i.name, i.ok, i.required, i.detail) for i in p.items)])


class CommandsPane:
    def __init__(self, cockpit: Cockpit, editor: MissionEditor) -> None:
        self.cockpit, self.editor = cockpit, editor
        gui = cockpit.gui
        # (what the commands with arguments take from this pane; any other is sent as it is)
        self.arguments: dict[str, Callable[[], dict[str, Any]]] = {
            ARM.name: lambda: {"query": None if editor.mission_id is None else {"mission_id": editor.mission_id}},
            TAKEOFF.name: lambda: {"height_m": float(self.height.value)}, START_MISSION.name: self._start}
        with gui.add_folder("Commands"):
            self.state = gui.add_markdown("state unknown")
            self.buttons: dict[str, viser.GuiButtonHandle] = {}
            for spec in buttons():
                self.buttons[spec.name] = b = gui.add_button(spec.button or spec.name, hint=spec.hint)
                b.on_click(partial(self._pressed, spec))
            self.ask = gui.add_markdown("", visible=False)
            self.slider = gui.add_slider("confirm", min=0, max=SLID, step=1, initial_value=0, visible=False,
                                         hint="drag it all the way to the right")
            self.cancel = gui.add_button("Cancel", visible=False)
            self.height = cockpit.control(gui.add_number("take-off height (m)", initial_value=1.2, min=0.1, max=4.0,
                                                         step=0.1))
            self.override = cockpit.control(gui.add_checkbox("fly even if the energy check says no",
                                                             initial_value=False))
            with gui.add_folder("Pre-flight checklist") as self.checklist_folder:
                self.checklist = gui.add_markdown("not checked yet")
        self.slider.on_update(self._slid)
        self.cancel.on_click(lambda _: self._close())
        self._asking: CommandSpec | None = None
        self._asked_at = 0.0
        self._steps = 0  # values the slider passed through on its way to the end
        self._snapshot: VehicleSnapshot | None = None

    def _start(self) -> dict[str, Any]:
        if self.editor.mission_id is None:
            raise Refused("no mission to start: plan one on Plan (click on the ground) or pick a stored one", 409)
        return {"mission_id": self.editor.mission_id, "override_energy": bool(self.override.value)}

    def _send(self, spec: CommandSpec) -> None:
        self.cockpit.api.command(spec, **self.arguments.get(spec.name, dict)())

    # --- the confirmation --------------------------------------------------------------------
    def _pressed(self, spec: CommandSpec, _: object) -> None:
        if spec.confirm is None:
            self.cockpit.attempt(partial(self._send, spec))
            return
        if spec is ARM and not self._ready():
            return
        self._asking, self._asked_at, self._steps = spec, time.monotonic(), 0
        self.ask.content = f"**Slide to {spec.confirm}** (or Cancel)"
        set_value(self.slider, 0)
        self.ask.visible = self.slider.visible = self.cancel.visible = True

    def _ready(self) -> bool:
        """The checklist read again before Arm; a red item refuses it here, named, as the API would."""
        try:
            p = self.cockpit.api.preflight(self.editor.mission_id)
        except Refused as exc:
            self.cockpit.refused("Pre-flight check", exc.reason)
            return False
        self.checklist.content = checklist(p)
        red = [f"{i.name}: {i.detail}" for i in p.items if i.required and not i.ok]
        if red:
            self.cockpit.refused("Not ready to arm", "; ".join(red))
        return not red

    async def _slid(self, event: viser.GuiEvent[viser.GuiSliderHandle[int]]) -> None:
        """Each value the slider sends, on viser's event loop as it arrives: viser runs a plain
        callback later on a thread pool, where it reads the slider's latest value, and on a busy
        station that is the end for every step of a drag, refused as a click."""
        if event.client is None or self._asking is None:
            return  # (set here, not by the pilot)
        value = self.slider.value
        self._asked_at = time.monotonic()  # (a pilot still sliding is not letting it lapse)
        if value < SLID:
            self._steps += value > 0
            return
        if self._steps < TRAVEL_STEPS:
            self._steps = 0
            self.ask.content = (f"**Slide to {self._asking.confirm}**: drag the slider, a click at its end is "
                                "not enough")
            set_value(self.slider, 0)
            return
        spec = self._asking
        self._close()
        done = asyncio.get_running_loop().run_in_executor(None, self.cockpit.attempt, partial(self._send, spec))
        done.add_done_callback(_reported)  # (off the loop: the command waits on the API)

    def _close(self) -> None:
        self._asking = None
        self.ask.visible = self.slider.visible = self.cancel.visible = False
        set_value(self.slider, 0)

    # --- drawing ---------------------------------------------------------------------------
    def refresh(self) -> None:
        """The checklist, while the vehicle is on the ground (a call to the API: every few seconds)."""
        snap = self._snapshot
        if snap is not None and "arm" in snap.allowed_commands:
            self.checklist.content = checklist(self.cockpit.api.preflight(self.editor.mission_id))
        self.checklist_folder.visible = snap is None or "arm" in snap.allowed_commands

    def draw(self, now: Now) -> None:
        snap = self._snapshot = now.snapshot
        allowed = set(snap.allowed_commands) if snap is not None else set()
        mine = self.cockpit.mine
        following = likely_next(snap.state if snap else "", allowed, self.editor.mission_id)
        for command, button in self.buttons.items():
            button.disabled = not mine or command not in allowed
            button.color = "green" if mine and command == following else None
        if self._asking is not None and (self._asking.name not in allowed or not mine
                                         or time.monotonic() - self._asked_at > ASK_S):
            self._close()  # (the state moved on, the lease went, or the pilot let it lapse)
        self.state.content = _progress(now)


def _reported(done: asyncio.Future[None]) -> None:
    """A command's unexpected failure printed, as viser prints its callbacks'."""
    if (exc := done.exception()) is not None:
        traceback.print_exception(exc)


def _progress(now: Now) -> str:
    m, snap = now.mission, now.snapshot
    state = snap.state.replace("_", " ") if snap else "unknown"
    if m is None or m.mission_id is None and m.of_legs == 0:
        return f"state **{state}** · no mission"
    eta = "" if m.eta_s is None else f" · ETA {m.eta_s:.0f} s"
    leg = min(m.leg + 1, m.of_legs)
    return (f"state **{state}** · mission {m.mission_id or ''}: waypoint {leg} of {m.of_legs} ({m.state}){eta} · "
            f"reached {len(m.reached)}")
