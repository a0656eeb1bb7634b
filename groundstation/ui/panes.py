"""One browser's panes and controls: battery, altitude, duty cycle, thermal camera, faults, link,
mission, events and (emulated vehicle only) fault injection, with the pilot lease and an
EMERGENCY STOP always at the top. Controls act through the REST API (`client.ApiClient`) with
this browser's own lease; an observer sees everything and its controls stay disabled."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
import viser

from groundstation.ui.client import ApiClient, Refused
from groundstation.ui.editor import MissionEditor
from groundstation.ui.faults import FaultsPane
from groundstation.ui.messages import Toasts
from groundstation.ui.parameters import ParametersPane
from groundstation.ui.replay import ReplayPane
from protocols.messages import (
    Battery,
    DutyCycle,
    FaultResiduals,
    FaultStatus,
    LinkEvent,
    LinkHealth,
    MissionStatus,
    RecorderStatus,
    SessionEvent,
    ThermalFrame,
)
from protocols.status import ReplayState, VehicleSnapshot

THERMAL_SCALE = 8  # 32 x 24 -> 256 x 192 on screen
NO_THERMAL_S = 3.0  # no frame for this long: "no thermal camera"
STATE_COLOUR: dict[str, Literal["green", "orange", "red"]] = {"ok": "green", "low": "orange", "critical": "red"}


@dataclass
class Now:
    """What the panes draw, gathered once per refresh for every browser."""

    snapshot: VehicleSnapshot | None = None
    pilot: str | None = None  # who holds the lease
    battery: Battery | None = None
    duty: DutyCycle | None = None
    fault: FaultStatus | None = None
    health: LinkHealth | None = None
    link_event: LinkEvent | None = None
    mission: MissionStatus | None = None
    thermal: ThermalFrame | None = None
    thermal_age_s: float = math.inf
    thermal_rgb: np.ndarray | None = None  # the frame as drawn (once for every browser)
    altitude: tuple[np.ndarray, ...] = ()  # (t, separation, height, setpoint) over the last 60 s
    residuals: FaultResiduals | None = None
    recorder: RecorderStatus | None = None
    residual_series: dict[str, tuple[tuple[str, ...], tuple[np.ndarray, ...]]] = field(default_factory=dict)
    events: list[SessionEvent] = field(default_factory=list)  # newest last
    replay: ReplayState | None = None  # where a replay is (None: a vehicle is flown)


CAMERAS = ("follow in flight", "follow", "top-down", "free")
IN_FLIGHT_SEP_M = 0.15  # off the floor by this much: in flight, for the camera
TOP_DOWN_M = np.array([0.0, -0.3, 5.0])  # (a little south of straight above: the view keeps north up)
JOB_POLL_S = 0.5  # log work's progress, read this often while the pane waits for it


class Console:
    """The panes of one connected browser."""

    editor: MissionEditor

    def __init__(self, client: viser.ClientHandle, api: ApiClient, emulated: bool, replay: bool = False) -> None:
        self.client, self.api = client, api
        gui = client.gui
        self.stop = gui.add_button("EMERGENCY STOP", color="red", hint="motors off and disarmed at once: BEAVIS floats")
        self.stop.on_click(lambda _: self._do("POST", "/commands/emergency_stop"))
        self.lease = gui.add_markdown("observing")
        self.take = gui.add_button("Take control", hint="take the pilot lease (the pilot who holds it is told)")
        self.take.on_click(lambda _: self._attempt(self.api.take_over))
        self.camera = gui.add_dropdown("camera", CAMERAS, initial_value=CAMERAS[0],
                                       hint="follow in flight: free on the ground, following once off it")
        self.replay = ReplayPane(gui, api, self._refused) if replay else None
        self.controls: list[Any] = [self.stop]
        self.toasts = Toasts(client)
        self._view_at_takeoff: tuple[np.ndarray, np.ndarray] | None = None  # (camera position, look-at)
        self.commands: dict[str, Any] = {"emergency_stop": self.stop}  # command (states.ALLOWED's name) -> button
        self._seen_t_ns = time.monotonic_ns()  # events before this browser came are history, not news
        self._stored_ids: dict[str, str] = {}
        self._battery_state = "ok"
        self._thermal_id: int | None = None
        self._build_panes(gui, emulated)
        if self.replay is not None and self.replay.mission is not None:
            self.editor.show(self.replay.mission)  # (the flight's plan in the scene, as it was flown)

    # --- construction ----------------------------------------------------------------------
    def _build_panes(self, gui: Any, emulated: bool) -> None:
        with gui.add_folder("Battery"):
            self.battery = gui.add_markdown("no battery report yet")
        with gui.add_folder("Altitude"):
            zero = np.zeros(1)
            series = ({"label": "t (s)"}, {"label": "separation (m)", "stroke": "red"},
                      {"label": "height (m)", "stroke": "blue"},
                      {"label": "setpoint (m)", "stroke": "orange", "dash": [5, 5]})
            self.altitude = gui.add_uplot((zero, zero, zero, zero), series, scales={"x": {"time": False}}, aspect=2.0)
        with gui.add_folder("Duty cycle"):
            self.duty_bars = [gui.add_progress_bar(0.0, color="teal") for _ in range(4)]
            self.duty = gui.add_markdown("")
        with gui.add_folder("Thermal camera"):
            self.thermal = gui.add_image(np.zeros((24 * THERMAL_SCALE, 32 * THERMAL_SCALE, 3), np.uint8), format="jpeg")
            self.thermal_text = gui.add_markdown("no thermal camera")
        self.faults = FaultsPane(gui, self.client)
        with gui.add_folder("Link"):
            self.link = gui.add_markdown("")
        with gui.add_folder("Mission"):
            self._build_mission(gui)
        with gui.add_folder("Events"):
            self.events = gui.add_markdown("")
        self.params = ParametersPane(gui, self.api, self._refused)
        with gui.add_folder("Logs", expand_by_default=False):
            self.recording = gui.add_markdown("")
            self.logs = gui.add_markdown("no flight recorded yet")
            self.recover = gui.add_button("Recover unfinished logs", visible=False,
                                          hint="copy what each unfinished log holds into a new finished file")
            self.log_work = gui.add_markdown("")  # a long recovery's progress
        self.recover.on_click(lambda _: self._attempt(self._recover_logs))
        self._this_run: frozenset[str] = frozenset()  # the files this run's recorder wrote (some still open)
        self._unfinished: list[str] = []
        if emulated:
            with gui.add_folder("Inject (simulator)", expand_by_default=False):
                self._build_inject(gui)

    def _button(self, gui: Any, label: str, action: Callable[[], Any], hint: str | None = None,
                command: str | None = None) -> None:
        """A control; one that sends `command` is enabled only while the session allows it."""
        b = gui.add_button(label, hint=hint)
        b.on_click(lambda _: self._attempt(action))
        self.controls.append(b)
        if command is not None:
            self.commands[command] = b

    def _build_mission(self, gui: Any) -> None:
        self.mission = gui.add_markdown("no mission")
        self.stored = gui.add_dropdown("stored missions", ("(none)",))
        self.stored.on_update(lambda _: self._attempt(self._load_stored))
        new = gui.add_button("New mission", hint="plan a new one: click on the ground to add waypoints")
        new.on_click(lambda _: self.editor.new())
        upload = gui.add_upload_button("Import a mission file", mime_type="application/json")
        upload.on_upload(lambda _: self._attempt(lambda: self._import(upload.value.content)))
        self.export = gui.add_markdown("")
        self.editor = MissionEditor(self.client, self.api, self._refused)
        self.override = gui.add_checkbox("fly even if the energy check says no", initial_value=False)
        self.controls.append(self.override)
        self._button(gui, "Start mission", self._start, command="start_mission")
        self.height = gui.add_number("take-off height (m)", initial_value=1.2, min=0.1, max=4.0, step=0.1)
        self.controls.append(self.height)
        for label, path, command in (("Arm", "arm", "arm"), ("Pause", "pause", "pause"), ("Resume", "resume", "resume"),
                                     ("Skip", "skip", "skip"), ("Return", "return", "return_home"),
                                     ("Land", "land", "land")):
            self._button(gui, label, partial(self._post, f"/commands/{path}"), command=command)
        self._button(gui, "Take off", lambda: self._post("/commands/takeoff", height_m=self.height.value),
                     command="takeoff")
        self._button(gui, "Disarm", partial(self._post, "/commands/disarm"),
                     "on the ground only; in the air, the EMERGENCY STOP cuts the motors", command="disarm")

    def _build_inject(self, gui: Any) -> None:
        self.fail_motor = gui.add_dropdown("motor", ("1", "2", "3", "4"))
        self.controls.append(self.fail_motor)
        self._button(gui, "Fail motor", lambda: self._post("/inject/motor", motor=int(self.fail_motor.value)))
        self._button(gui, "Motors healthy", lambda: self._post("/inject/clear"))
        self._button(gui, "Gust 1.5 m/s", lambda: self._post("/inject/gust", vx_mps=1.5, vy_mps=0.0))
        self._button(gui, "Cut the link 1 s", lambda: self._post("/inject/link_cut", duration_s=1.0))
        self._button(gui, "Box below (0.3 m)", lambda: self._below(0.3, None),
                     "a 0.5 m square box 0.3 m high under the vehicle for a minute: what the ToF sees")
        self._button(gui, "Warm patch below (45 °C)", lambda: self._below(0.0, 45.0),
                     "a 0.5 m square at 45 °C under the vehicle for a minute: what the thermal camera sees")

    def _below(self, top_m: float, temp_c: float | None) -> None:
        """A 0.5 m square under the vehicle for a minute."""
        x, y, _ = self.api.call("GET", "/vehicle")["position_m"]
        self._post("/inject/obstacle", x_min=x - 0.25, x_max=x + 0.25, y_min=y - 0.25, y_max=y + 0.25, top_m=top_m,
                   duration_s=60.0, temp_c=temp_c)

    def _post(self, path: str, **body: Any) -> Any:
        return self.api.call("POST", path, json=body) if body else self.api.call("POST", path)

    def _refused(self, title: str, reason: str) -> None:
        self.toasts.say("refused", title, reason, colour="red")

    def _load_stored(self) -> None:
        mission_id = self._stored_ids.get(self.stored.value)
        if mission_id is not None and mission_id != self.editor.mission_id:
            self.editor.load(mission_id)

    def _import(self, content: bytes) -> None:
        record = self.api.call("POST", "/missions/import", content=content,
                               headers={"Content-Type": "application/json"})
        self.editor.load(record["id"])

    def _start(self) -> None:
        if self.editor.mission_id is None:
            raise Refused("no mission to start: plan one (click on the ground) or pick a stored one", 409)
        self.api.call("POST", "/commands/start", json={"mission_id": self.editor.mission_id,
                                                       "override_energy": bool(self.override.value)})

    def _refresh_stored(self) -> None:
        """The stored missions in the dropdown (every few seconds: it is a call to the API)."""
        listed = self.api.call("GET", "/missions")
        self._stored_ids = {f"{m['name'] or 'unnamed'} · {m['id']}": m["id"] for m in listed if m["valid"]}
        current = next((k for k, v in self._stored_ids.items() if v == self.editor.mission_id), "(none)")
        self.stored.options = ("(none)", *self._stored_ids)
        if self.stored.value != current:
            self.stored.value = current
        mid = self.editor.mission_id
        self.export.content = "" if mid is None else f"[export the mission file](/api/v1/missions/{mid}/export)"

    def refresh_lists(self) -> None:
        """What is read from the API rather than the bus: stored missions, parameters, logs
        (every few seconds, on a thread of their own: a slow call never holds up the panes)."""
        for refresh in (self._refresh_stored, self.params.refresh, self._refresh_logs):
            self._attempt(refresh)

    def _refresh_logs(self) -> None:
        """The recorded flights, newest first, each a download link, its flight report and its
        CSV export (the browser's cookie is its token)."""
        logs = sorted(self.api.call("GET", "/logs"), key=lambda log: -log["modified_unix_s"])
        names = {log["name"] for log in logs}
        self._unfinished = [log["name"] for log in logs if not log.get("finished", True)  # (a killed station's:
                            and log["name"] not in self._this_run  # not the one being written, nor one recovered)
                            and log["name"].removesuffix(".mcap") + ".recovered.mcap" not in names]
        self.recover.visible = bool(self._unfinished)
        self.logs.content = "  \n".join(
            f"[{log['name']}](/api/v1/logs/{log['name']}) · [report](/api/v1/logs/{log['name']}/report) · "
            f"[CSV](/api/v1/logs/{log['name']}/export?format=csv) · {log['size_bytes'] / 1e6:.2f} MB · "
            f"{time.strftime('%Y-%m-%d %H:%M', time.localtime(log['modified_unix_s']))}"
            + (" · **unfinished**" if log["name"] in self._unfinished else "") for log in logs
        ) or "no flight recorded yet"

    def _recover_logs(self) -> None:
        for name in self._unfinished:
            made = self._job_done(self.api.call("POST", f"/logs/{name}/recover"))
            self.client.add_notification("Log recovered", f"{name}: its whole chunks are in {made['name']}",
                                         color="green", auto_close_seconds=8.0)
        self._refresh_logs()

    def _job_done(self, answer: Any) -> Any:
        """The answer of log work, waited for when it came as a job (202), its progress shown in
        the Logs pane meanwhile; a failed job's refusal raised as the request's would be."""
        if not (isinstance(answer, dict) and "job_id" in answer):
            return answer
        try:
            while answer["state"] in ("waiting", "running"):
                self.log_work.content = f"{answer['what']}: {100 * answer['progress']:.0f} %"
                time.sleep(JOB_POLL_S)
                answer = self.api.call("GET", f"/jobs/{answer['job_id']}")
            return self.api.call("GET", f"/jobs/{answer['job_id']}/result")
        finally:
            self.log_work.content = ""

    # --- actions ---------------------------------------------------------------------------
    def _attempt(self, action: Callable[[], Any]) -> None:
        """Carry out a control's action; a refusal is shown, never swallowed."""
        try:
            action()
        except Refused as exc:
            self.toasts.say("refused", "Refused", exc.reason, colour="red")

    def _do(self, method: str, path: str) -> None:
        self._attempt(lambda: self.api.call(method, path))

    # --- drawing ---------------------------------------------------------------------------
    def draw(self, now: Now, vehicle: np.ndarray) -> None:
        mine = now.pilot is not None and now.pilot == self.api.pilot and self.api.is_pilot and now.replay is None
        self.lease.content = "**pilot** (you hold the lease)" if mine else (
            f"observing: **{now.pilot}** holds the lease" if now.pilot else "observing: nobody holds the lease")
        if now.replay is not None and self.replay is not None:
            self.lease.content = "**REPLAY**: a recorded flight, no vehicle; every command is refused"
            self.replay.draw(now.replay)
        self.take.visible = not mine and now.replay is None
        for c in (*self.controls, *self.params.writable):
            c.disabled = not mine
        self._draw_commands(now, mine)
        self._draw_battery(now)
        self._draw_duty(now)
        self._draw_thermal(now)
        self.faults.draw(now.fault, now.residuals, now.residual_series)
        self._draw_link(now)
        self._draw_mission(now)
        self._draw_events(now)
        self._draw_recording(now.recorder)
        if now.altitude:
            self.altitude.data = now.altitude
        self._draw_camera(now, vehicle)

    def _draw_camera(self, now: Now, vehicle: np.ndarray) -> None:
        """The camera preset: following keeps the user's view of the vehicle, moved with it; in
        "follow in flight" the view the user had at take-off comes back at touchdown."""
        mode = self.camera.value
        flying = now.snapshot is not None and now.snapshot.separation_m > IN_FLIGHT_SEP_M
        cam = self.client.camera
        if cam.update_timestamp == 0.0:
            return  # (the page has not said where its camera is yet)
        if mode == "follow in flight" and flying != (self._view_at_takeoff is not None):
            if flying:
                self._view_at_takeoff = (cam.position, cam.look_at)
            else:
                assert self._view_at_takeoff is not None
                (cam.position, cam.look_at), self._view_at_takeoff = self._view_at_takeoff, None
        if mode == "follow" or (mode == "follow in flight" and flying):
            cam.position, cam.look_at = cam.position - cam.look_at + vehicle, vehicle
        elif mode == "top-down":
            cam.position, cam.look_at = vehicle + TOP_DOWN_M, vehicle

    def _draw_commands(self, now: Now, mine: bool) -> None:
        """Each command's button enabled as the session's state table says (`allowed_commands`),
        the likely next one in green."""
        allowed = set(now.snapshot.allowed_commands) if now.snapshot is not None else set()
        following = _likely_next(now.snapshot.state if now.snapshot else "", allowed, self.editor.mission_id)
        for command, button in self.commands.items():
            button.disabled = not mine or command not in allowed
            if command != "emergency_stop":
                button.color = "green" if mine and command == following else None

    def _draw_battery(self, now: Now) -> None:
        b = now.battery
        if b is None:
            return
        if b.state != self._battery_state:
            self._battery_state = b.state
            if b.state != "ok":
                # (low stays too, in orange, until the pilot closes it: it means a short flight)
                self.toasts.say("battery", f"Battery {b.state}", f"{b.charge_pct:.0f} % left ({b.vbat_v:.2f} V)",
                                alarm=True, colour=STATE_COLOUR[b.state])
        left = "" if b.remaining_s is None else f" · **{b.remaining_s / 60:.0f} min** left at this duty"
        colour = STATE_COLOUR.get(b.state, "black")
        self.battery.content = (f"**{b.vbat_v:.2f} V** · **{b.charge_pct:.0f} %**{left}  \n"
                                f"<span style='color:{colour}'>■ {b.state.upper()}</span> · "
                                f"{b.current_a * 1000:.0f} mA · {b.used_mAh:.1f} mAh used")

    def _draw_duty(self, now: Now) -> None:
        d = now.duty
        if d is None:
            return
        for bar, share in zip(self.duty_bars, d.on_fraction_10s, strict=True):
            bar.value = 100.0 * share
        mean = 100.0 * sum(d.on_fraction_10s) / 4
        left = None if now.battery is None else now.battery.remaining_s
        endurance = "" if left is None else f" · endurance {left / 60:.0f} min"
        shares = " / ".join(f"{100 * s:.0f}" for s in d.on_fraction_10s)
        self.duty.content = f"M1..M4 on {shares} % (10 s) · mean {mean:.0f} %{endurance}"

    def _draw_thermal(self, now: Now) -> None:
        f = now.thermal
        if f is None or now.thermal_age_s > NO_THERMAL_S:
            stale = f"no frame for {now.thermal_age_s:.0f} s"
            self.thermal_text.content = "**no thermal camera**" if f is None else stale
            return
        if f.frame_id != self._thermal_id and now.thermal_rgb is not None:  # (a new frame: 4 a second)
            self._thermal_id = f.frame_id
            self.thermal.image = now.thermal_rgb
        self.thermal_text.content = (f"min **{f.min_c:.1f} °C** · max **{f.max_c:.1f} °C** · frame {f.frame_id} · "
                                     f"{f.dropped} dropped")

    def _draw_link(self, now: Now) -> None:
        h, ev = now.health, now.link_event  # (the event: before the first health report)
        connected = h.connected if h else (ev.connected if ev else False)
        uri = h.uri if h else (ev.uri if ev else "")
        text = f"{uri} · **{'connected' if connected else 'LOST'}**"
        if h is not None:
            rtt = "" if math.isnan(h.rtt_ms) else f" · RTT {h.rtt_ms:.0f} ms"
            text += (f"  \nloss {h.loss_pct:.1f} %{rtt} · up {h.up_bps / 1000:.1f} / down {h.down_bps / 1000:.1f} kbps"
                     f" · {100 * h.radio_share:.0f} % of 250 kbps")
        self.link.content = text

    def _draw_mission(self, now: Now) -> None:
        m, snap = now.mission, now.snapshot
        state = snap.state if snap else "unknown"
        if m is None or m.mission_id is None and m.of_legs == 0:
            self.mission.content = f"state **{state}** · no mission"
            return
        eta = "" if m.eta_s is None else f" · ETA {m.eta_s:.0f} s"
        leg = min(m.leg + 1, m.of_legs)
        self.mission.content = (f"state **{state}** · mission {m.mission_id or ''}: waypoint {leg} of {m.of_legs} "
                                f"({m.state}){eta} · reached {len(m.reached)}")

    def _draw_recording(self, r: RecorderStatus | None) -> None:
        self._this_run = frozenset(Path(f).name for f in r.files) if r is not None else frozenset()
        if r is None:
            self.recording.content = "not recording"
        elif r.error:
            self.recording.content = f"<span style='color:red'>**■ {r.error}**</span>"
        else:
            dropped = f" · **{r.dropped} dropped**" if r.dropped else ""
            self.recording.content = f"recording to `{Path(r.file).name}` · {r.written} messages{dropped}"

    def _draw_events(self, now: Now) -> None:
        for ev in (e for e in now.events if e.t_ns > self._seen_t_ns):
            self.toasts.event(ev)
            self._seen_t_ns = ev.t_ns
        wall = time.time() - time.monotonic_ns() / 1e9  # (event times are the monotonic clock's)
        self.events.content = "  \n".join(
            f"`{time.strftime('%H:%M:%S', time.localtime(wall + e.t_ns / 1e9))}` **{e.kind}** {e.reason}"
            for e in reversed(now.events[-15:]))


def _likely_next(state: str, allowed: set[str], mission_id: str | None) -> str | None:
    """The command a pilot most likely gives next in `state` (the one the panel shows in green)."""
    wanted = {"disarmed": "arm", "landed": "arm", "emergency_stopped": "arm",
              "armed": "start_mission" if mission_id is not None else "takeoff",
              "holding": "resume" if "resume" in allowed else "start_mission" if mission_id is not None else "land"}
    command = wanted.get(state)
    return command if command in allowed else None
