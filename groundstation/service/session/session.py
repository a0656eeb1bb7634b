"""The flight session: one vehicle's life from connecting to landing, as the state machine of
states.py around the link and the control loop.

Built from parts, each a file of its own, the way cflib's Crazyflie is: `commands` (what the pilot
asks, refused by the state table), `autopilot` (what the session does by itself from the bus: the
mission, the failsafes, fault recovery, link loss), `params` (the vehicle's), `world` (injections
into the emulated world) and `readouts` (status and summaries). What they share, the state and
what the session knows, is its `Machine` (machine.py); this module adds the life cycle: connecting
(or finding the vehicle already in the air), retrying, and closing. The per-tick work runs in the
control loop's thread, on the state it has just published.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
import time
from pathlib import Path

from groundstation.adapters.link.camera import CameraLink
from groundstation.adapters.link.emulator import Emulator, EmulatorError
from groundstation.adapters.link.errors import LinkError
from groundstation.adapters.link.vehicle import VehicleLink
from groundstation.core.bus import Bus
from groundstation.core.config import SessionConfig, toc_cache_dir
from groundstation.core.state_table import CommandRefused
from groundstation.core.tracking.live_tracker import LiveTracker
from groundstation.service.session.autopilot import REST_SEP_M, Autopilot
from groundstation.service.session.battery import BatteryMeter
from groundstation.service.session.commands import Commands
from groundstation.service.session.control_loop import ControlLoop
from groundstation.service.session.duty_cycle import DutyMeter
from groundstation.service.session.machine import Machine
from groundstation.service.session.readouts import Readouts
from groundstation.service.session.vehicle_params import VehicleParams
from groundstation.service.session.world import World
from protocols.states import SessionState

S = SessionState
FIRST_TICKS = 25  # a new connection's first estimates (0.25 s): its separation is the ToF's by then


class Session(Machine):
    def __init__(self, bus: Bus, cfg: SessionConfig | None = None) -> None:
        cfg = cfg or SessionConfig()
        super().__init__(bus, cfg, VehicleLink(bus, str(toc_cache_dir()), lost_after_s=cfg.link_timeout_s))
        # They live on the bus: the session hears the battery as everyone does, on /vehicle/battery.
        self.meters = (BatteryMeter(bus, cfg.profile), DutyMeter(bus))
        self._retry: threading.Thread | None = None
        self.camera: CameraLink | None = None
        self.tracker: LiveTracker | None = None
        self._run_dir: Path | None = None
        self.commands = Commands(self)
        self.params = VehicleParams(self.link)
        self.world = World(self)
        self.readouts = Readouts(self, self.world, self.commands)
        self.autopilot = Autopilot(self, self.commands)

    # --- life cycle ----------------------------------------------------------------------------
    def start(self, timeout_s: float = 20.0, retry_s: float | None = None) -> None:
        """Connect (starting the emulator for link "sim"). Unreachable: CommandRefused, or with
        `retry_s` the session stays disconnected and keeps trying every retry_s in the background
        (a vehicle switched on after the station, a radio plugged in late)."""
        try:
            if self.cfg.link == "sim":
                cfg = self.cfg
                self.emulator = Emulator(self.run_dir, seed=cfg.seed, battery_pct=cfg.sim_battery_pct,
                                         thermal=cfg.sim_thermal, world=cfg.world, camera=cfg.sim_camera,
                                         home_m=cfg.home_m, radio_share=cfg.radio_share,
                                         thermal_every=cfg.sim_thermal_every)
            self._connect(timeout_s)
            self._start_camera()
        except (LinkError, EmulatorError) as exc:
            if retry_s is None or self.emulator is not None:
                raise CommandRefused(str(exc), 503) from None
            self._retry = threading.Thread(
                target=self._keep_trying, args=(retry_s, timeout_s), name="session-connect", daemon=True
            )
            self._retry.start()

    def _start_camera(self) -> None:
        """The front camera's link and the person tracker, where there is a camera: a real deck's
        (--camera) or the emulated vehicle's. They run on threads of their own, apart from the loop."""
        uri = self.cfg.camera or (self.emulator.camera_uri if self.emulator is not None else None)
        if uri is None:
            return
        self.camera = CameraLink(self.bus, uri).start()
        self.tracker = LiveTracker(self.bus).start()
        self.camera_uri = uri

    def _connect(self, timeout_s: float) -> None:
        uri = self.emulator.uri if self.emulator is not None else self.cfg.link
        with self.lock:
            self.go(S.CONNECTING, f"connecting to {uri}", "auto")
        try:
            self.link.open(uri, timeout_s=timeout_s)
        except LinkError as exc:
            with self.lock:
                self.go(S.DISCONNECTED, str(exc), "auto")
            raise
        self.loop = ControlLoop(self.bus, self.link, detector=self.cfg.detector, params=self.cfg.params,
                                home_m=self.cfg.home_m)
        self._found(uri)

    def _found(self, uri: str) -> None:
        """Connected: the vehicle as it is. One still armed and in the air (this station's flight
        process restarted, or a new station took over) is held where it is, never re-armed; one
        armed on the floor is disarmed."""
        armed = self.link.wait_armed_state(timeout_s=1.0)
        deadline = time.monotonic() + 1.0
        while armed and self.state_ticks < FIRST_TICKS and time.monotonic() < deadline:
            time.sleep(0.02)  # (the estimate's first ticks: the separation the ToF gives)
        with self.lock:
            if armed and self.sep >= REST_SEP_M:
                self.hold(restart=True)
                self.start_flight()
                self.go(S.HOLDING, f"found the vehicle in the air at {uri} ({self.sep:.2f} m up, armed): "
                                    "holding where it is", "auto")
                return
            if armed:
                self.quietly(self.link.disarm)
            self.go(S.DISARMED, f"connected to {uri}" + (" (armed on the floor: disarmed)" if armed else ""), "auto")

    def _keep_trying(self, retry_s: float, timeout_s: float) -> None:
        while not self._closed.wait(retry_s):
            try:
                self._connect(timeout_s)
                return
            except LinkError:
                continue

    @property
    def run_dir(self) -> Path:
        """Where the emulated vehicle says where it is: the station's, or a private one of ours."""
        if self._run_dir is None:
            self._run_dir = Path(self.cfg.run_dir or tempfile.mkdtemp(prefix="beavis-run-"))
        return self._run_dir

    def close(self, leave_flying: bool = False) -> None:
        """Stop: the vehicle disarmed and the emulated one powered off; with `leave_flying` (this
        process hands the vehicle on) only the link closes: the vehicle's watchdog stops the motors
        and it floats, armed, until the next station takes it."""
        self._closed.set()
        if self._retry is not None:
            self._retry.join(timeout=30.0)
        if self.loop is not None:
            self.loop.stop()
        for part in (self.tracker, self.camera):
            if part is not None:
                part.stop()
        if self.link.connected and not leave_flying:
            self.quietly(self.link.disarm)
        self.link.close()
        if self.emulator is not None:
            self.emulator.detach() if leave_flying else self.emulator.stop()
        if self._run_dir is not None and self.cfg.run_dir is None and not leave_flying:
            shutil.rmtree(self._run_dir, ignore_errors=True)  # (our private one)
