"""The Duty cycle pane: each motor's share of time on over the last 10 s (what BEAVIS's
endurance rests on: it hovers for free, and every second a motor runs costs charge)."""

from __future__ import annotations

from groundstation.service.ui.cockpit import Cockpit, Now, set_value


class DutyPane:
    def __init__(self, cockpit: Cockpit) -> None:
        gui = cockpit.gui
        with gui.add_folder("Duty cycle"):
            self.bars = [gui.add_progress_bar(0.0, color="teal") for _ in range(4)]
            self.text = gui.add_markdown("")

    def draw(self, now: Now) -> None:
        d = now.duty
        if d is None:
            return
        for bar, share in zip(self.bars, d.on_fraction_10s, strict=True):
            set_value(bar, 100.0 * share)
        mean = 100.0 * sum(d.on_fraction_10s) / 4
        left = None if now.battery is None else now.battery.remaining_s
        endurance = "" if left is None else f" · endurance {left / 60:.0f} min"
        shares = " / ".join(f"{100 * s:.0f}" for s in d.on_fraction_10s)
        self.text.content = f"M1..M4 on {shares} % (10 s) · mean {mean:.0f} %{endurance}"
