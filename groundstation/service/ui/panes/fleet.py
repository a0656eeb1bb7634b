"""The Fleet pane (Fly, a station flying several vehicles): one card per vehicle, as
QGroundControl's vehicle list: its id in its colour, state, battery and minutes left (a flight's
at hover on the ground), link, rotor fault, and who holds its lease; the vehicle every other pane
shows, chosen here; and the group commands, land all and return all (STOP ALL is beside the
EMERGENCY STOP), each asking first, naming every vehicle."""

from __future__ import annotations

from collections.abc import Callable

from groundstation.service.ui.cockpit import Cockpit, FleetCard, Now
from protocols.commands import LAND, RETURN_HOME, CommandSpec


def card(c: FleetCard, shown: bool) -> str:
    """One vehicle's row of the fleet's table (the one shown in bold)."""
    b = c.battery
    charge = "battery ?" if b is None else f"{b.charge_pct:.0f} %" + (
        "" if b.remaining_s is None else f" · {b.remaining_s / 60:.0f} min")
    name = f"**{c.vehicle}** ◀" if shown else c.vehicle
    return (f"| <span style='color:{c.colour}'>●</span> {name} | {c.state.replace('_', ' ')} | {charge} | "
            f"{c.link} | {c.fault} | {c.pilot or 'nobody'} |")


class FleetPane:
    def __init__(self, cockpit: Cockpit, show: Callable[[str], None], group: Callable[[CommandSpec], None],
                 fleet: tuple[str, ...]) -> None:
        """`show`: the panes made to show a vehicle; `group`: a group command asked for (and confirmed)."""
        gui = cockpit.gui
        with gui.add_folder("Fleet"):
            self.shown = gui.add_dropdown("vehicle shown", fleet, initial_value=fleet[0],
                                          hint="the vehicle every pane shows and the EMERGENCY STOP stops")
            self.shown.on_update(lambda _: cockpit.attempt(lambda: show(self.shown.value)))
            self.table = gui.add_markdown("")
            self.land = cockpit.control(gui.add_button("Land all", hint="every vehicle lands where it is, once "
                                                       "confirmed"))
            self.land.on_click(lambda _: group(LAND))
            self.ret = cockpit.control(gui.add_button("Return all", hint="every vehicle flies home and lands, once "
                                                      "confirmed"))
            self.ret.on_click(lambda _: group(RETURN_HOME))

    def draw(self, now: Now) -> None:
        head = "| vehicle | state | battery | link | fault | lease |\n|---|---|---|---|---|---|\n"
        shown = f"\n\n<span data-beavis-shown='{now.vehicle}'></span>"  # (the status bar follows it: overlay.html)
        radio = f"\n\n{now.radio}" if now.radio else ""
        self.table.content = head + "\n".join(card(c, c.vehicle == now.vehicle) for c in now.fleet) + radio + shown
