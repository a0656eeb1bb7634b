"""The Fleet pane (Fly, a station flying several vehicles): one card per vehicle, as
QGroundControl's vehicle list: its id in its colour, state, battery and minutes left (a flight's
at hover on the ground), link, rotor fault, and who holds its lease. The panes below show the
first vehicle."""

from __future__ import annotations

from groundstation.service.ui.cockpit import Cockpit, FleetCard, Now


def card(c: FleetCard) -> str:
    """One vehicle's row of the fleet's table."""
    b = c.battery
    charge = "battery ?" if b is None else f"{b.charge_pct:.0f} %" + (
        "" if b.remaining_s is None else f" · {b.remaining_s / 60:.0f} min")
    return (f"| <span style='color:{c.colour}'>●</span> **{c.vehicle}** | {c.state.replace('_', ' ')} | {charge} | "
            f"{c.link} | {c.fault} | {c.pilot or 'nobody'} |")


class FleetPane:
    def __init__(self, cockpit: Cockpit) -> None:
        with cockpit.gui.add_folder("Fleet"):
            self.table = cockpit.gui.add_markdown("")

    def draw(self, now: Now) -> None:
        head = "| vehicle | state | battery | link | fault | lease |\n|---|---|---|---|---|---|\n"
        shown = f"\n\nthe panes below show **{now.fleet[0].vehicle}**" if now.fleet else ""
        self.table.content = head + "\n".join(card(c) for c in now.fleet) + shown
