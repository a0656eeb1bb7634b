"""The Replay pane (`beavis-gs replay`): which recording is playing and where, with play and
pause, a time slider and the speed. Every change goes through the API's `/replay`, as any client's
would; the pane follows what the replay reports, whoever moved it."""

from __future__ import annotations

import time

from groundstation.core.mission.model import Mission
from groundstation.service.ui.client import Refused
from groundstation.service.ui.cockpit import Cockpit, Now, set_value


class ReplayPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit = cockpit
        gui = cockpit.gui
        state = cockpit.api.replay()
        with gui.add_folder("Replay"):
            self.text = gui.add_markdown(f"**REPLAY** of `{state.file}`")
            self.play = gui.add_button("Pause", hint="play or pause the recording")
            self.time = gui.add_slider("time (s)", min=0.0, max=max(float(state.duration_s), 0.1), step=0.1,
                                       initial_value=0.0, hint="drag to any moment of the flight")
            self.speed = gui.add_slider("speed", min=0.1, max=10.0, step=0.1, initial_value=float(state.speed),
                                        hint="times the recorded pace")
        self.mission = Mission.model_validate_json(state.mission_json) if state.mission_json else None
        self._playing = state.playing
        self._drawing = False  # (a value set here, not by the user: no request)
        self.play.on_click(lambda _: self._send(playing=not self._playing))
        self.time.on_update(lambda _: self._send(position_s=float(self.time.value)))
        self.speed.on_update(lambda _: self._send(speed=float(self.speed.value)))

    def _send(self, playing: bool | None = None, position_s: float | None = None, speed: float | None = None) -> None:
        if self._drawing:
            return
        try:
            self.cockpit.api.control_replay(playing, position_s, speed)
        except Refused as exc:
            self.cockpit.refused("Replay", exc.reason)

    def draw(self, now: Now) -> None:
        s = now.replay
        if s is None:
            return
        self._playing = s.playing
        self._drawing = True
        try:
            set_value(self.time, round(s.position_s, 1))
            set_value(self.speed, s.speed)
        finally:
            self._drawing = False
        self.play.label = "Pause" if s.playing else "Play"
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(s.start_unix_s + s.position_s))
        self.text.content = (f"**REPLAY** of `{s.file}` · {s.position_s:.1f} of {s.duration_s:.1f} s at x{s.speed:g}"
                             f"{'' if s.playing else ' · paused'} · recorded {started}  \n"
                             "a recorded flight: nothing here commands a vehicle")
