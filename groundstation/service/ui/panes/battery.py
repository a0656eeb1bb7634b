"""The Battery pane: voltage, charge and the minutes left at the present duty, coloured by the
battery's state (low and critical also said as an alarm that stays until closed)."""

from __future__ import annotations

from groundstation.service.ui.cockpit import Cockpit, Now
from groundstation.service.ui.toasts import Colour
from protocols.states import BatteryState

STATE_COLOUR: dict[str, Colour] = {"ok": "green", "low": "orange", "critical": "red"}


class BatteryPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit = cockpit
        with cockpit.gui.add_folder("Battery"):
            self.text = cockpit.gui.add_markdown("no battery report yet")
        self._state = "ok"

    def draw(self, now: Now) -> None:
        b = now.battery
        if b is None:
            return
        if b.state != self._state:
            self._state = b.state
            if b.state != BatteryState.OK:
                # (low stays too, in orange, until the pilot closes it: it means a short flight)
                self.cockpit.toasts.say("battery", f"Battery {b.state}",
                                        f"{b.charge_pct:.0f} % left ({b.vbat_v:.2f} V)", alarm=True,
                                        colour=STATE_COLOUR[b.state])
        left = "" if b.remaining_s is None else f" · **{b.remaining_s / 60:.0f} min** left at this duty"
        colour = STATE_COLOUR.get(b.state, "black")
        self.text.content = (f"**{b.vbat_v:.2f} V** · **{b.charge_pct:.0f} %**{left}  \n"
                             f"<span style='color:{colour}'>■ {b.state.upper()}</span> · "
                             f"{b.current_a * 1000:.0f} mA · {b.used_mAh:.1f} mAh used")
