"""What the page tells the pilot, as toasts: one at a time per kind (a repeat replaces it, counted),
information closing by itself, alarms (an event's `severity`, a rotor fault, the battery low or
critical) staying until the pilot closes them. viser says nothing back when a toast is closed, so
a repeat always takes the place of its kind's last toast rather than updating it: an alarm closed
and raised again shows again. The whole list, with each one's severity, is behind the status
bar's messages item (`web/overlay.html`)."""

from __future__ import annotations

import time
from typing import Literal

import viser

from protocols.messages import SessionEvent
from protocols.states import EventKind, Severity

Colour = Literal["red", "orange", "green"]
INFO_S = 6.0  # an information toast closes by itself after this
TITLES = {EventKind.WAYPOINT: "Mission"}  # (the rest are titled by their kind)


class Toasts:
    """One browser's toasts, by kind."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        # kind -> (its toast, what it said, how many times, when shown)
        self._last: dict[str, tuple[viser.NotificationHandle, str, int, float]] = {}

    def say(self, kind: str, title: str, body: str, alarm: bool = False, colour: Colour | None = None) -> None:
        """Show `body` under `title`, in place of this kind's last toast (counted if it said the same)."""
        now = time.monotonic()
        last = self._last.get(kind)
        repeats = 1
        if last is not None:
            toast, said, count, shown = last
            if said == body and (alarm or now - shown < INFO_S):
                repeats = count + 1
            toast.remove()
        heading = title if repeats == 1 else f"{title} (x{repeats})"
        toast = self.client.add_notification(heading, body, with_close_button=True,
                                             auto_close_seconds=None if alarm else INFO_S,
                                             color=colour or ("red" if alarm else None))
        self._last[kind] = (toast, body, repeats, now)

    def event(self, ev: SessionEvent) -> None:
        """A session event worth a toast: every one but plain transitions (the state is on screen)
        and rotor faults (the Faults pane raises that alarm itself)."""
        if ev.kind == EventKind.FAULT and ev.reason.startswith("rotor fault"):
            return
        alarm = ev.severity == Severity.ALARM
        if ev.kind == EventKind.TRANSITION and not alarm:
            return
        title = ev.to_state.replace("_", " ") if ev.kind == EventKind.TRANSITION else TITLES.get(ev.kind, ev.kind)
        self.say(ev.kind, title.capitalize(), ev.reason, alarm=alarm)
