"""The emulated BEAVIS firmware: the vehicle a Crazyflie running the BEAVIS app is, around the
simulated plant stepped in real time.

The CRTP ports live in `ports/`, one handler each behind a router, as cflib splits them; this
module is the vehicle itself: arming, the motor watchdog, the battery's safety logic, the app
channel's commands, and the clock. `handle` takes one incoming packet and returns the replies;
`tick` advances the plant by 10 ms and returns the log data due. The transport (UDP, serial)
lives elsewhere and only moves bytes.
"""

from __future__ import annotations

import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from functools import partial

import numpy as np

from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.ports import Reply, Router
from firmware_bridge.ports.console import ConsolePort
from firmware_bridge.ports.link import LinkPort
from firmware_bridge.ports.log import LogPort, LogVariable
from firmware_bridge.ports.mem import MemPort
from firmware_bridge.ports.param import EXTENDED, READ_ONLY, Param, ParamPort, Params
from firmware_bridge.ports.platform import PlatformPort
from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.thermal import ThermalCamera, ThermalCameraParams
from firmware_bridge.wind import Gust, WindConfig
from firmware_bridge.world import terrain
from protocols import appchannel as app
from protocols.control_lines import SimTruth
from protocols.crtp import ParamChannel, PlatformChannel, Port
from protocols.errors import ProtocolError
from protocols.logblocks import LogType
from protocols.world import World

PROTOCOL_VERSION = 11  # log/param TOC v2 (>= 4) and extended param types v2 (>= 11)
FIRMWARE_VERSION = 0x0100  # BEAVIS app 1.0
TICK_S = 0.01
VBAT_FILTER_S = 5.0
PM_OK, PM_LOW, PM_SHUTDOWN = 0, 3, 4  # pm.state as the firmware reports it
THERMAL_CHUNKS_PER_TICK = 2  # a 37-chunk frame goes out in 19 of the 25 ticks before the next


class Firmware:
    """State of one emulated vehicle; thread-safe (`handle` from the transport, `tick` from the clock)."""

    def __init__(self, seed: int = 0, wind: WindConfig | None = None, soc: float = 1.0, thermal: bool = True,
                 world: World | None = None) -> None:
        self.lock = threading.Lock()
        self.plant = Plant(1, seed=seed, wind=wind, soc=soc, faults=FaultPlan.none(1),
                           terrain=None if world is None else terrain(world))
        self.sample = self.plant.step(np.zeros((1, 4)), TICK_S)
        self.ticks = 0
        self.armed = False
        self.pwm = np.zeros(4)  # what the motors are given
        self.last_seq = 0
        self.last_command_tick = -(10**9)
        self.watchdog_tripped = False
        self.watchdog_tripped_at: float | None = None  # monotonic time the watchdog last stopped the motors
        self.last_command_at = 0.0
        self._command_times: deque[float] = deque(maxlen=200)  # recent MotorCommand arrivals (watchdog tests)
        self._warned_low = False
        self._commanded = np.zeros(4)  # the last MotorCommand's PWM
        self.vbat_filtered = float(self.plant.battery.voltage_v[0])
        # The camera draws its noise from its own generator: the plant's stream stays the lockstep campaigns'.
        self.camera = ThermalCamera(np.random.default_rng([seed, 90640])) if thermal else None
        self._thermal_every = round(1.0 / (ThermalCameraParams().rate_hz * TICK_S))
        self._thermal_out: deque[bytes] = deque()
        self.thermal_frames = 0
        self.params = Params(self._param_table())
        # What else follows the vehicle's true pose each tick (the AI-deck's camera): t, position, heading.
        self.pose_sinks: list[Callable[[float, np.ndarray, float], None]] = []
        self.console = ConsolePort()
        self.log = LogPort(self._log_table())
        self.ports = Router({
            Port.LINK: LinkPort(lambda: self.console.say(b"BEAVIS emulated firmware 1.0\n")),
            Port.PLATFORM: PlatformPort(PROTOCOL_VERSION, self._app),
            Port.LOG: self.log,
            Port.PARAM: ParamPort(self.params),
            Port.MEM: MemPort(),
            Port.CONSOLE: self.console,
        })

    # --- tables ------------------------------------------------------------------------------
    def _log_table(self) -> list[LogVariable]:
        s = lambda: self.sample  # noqa: E731 - the latest sensor sample
        f, u8, u16, i8, i16 = LogType.FLOAT, LogType.U8, LogType.U16, LogType.I8, LogType.I16
        v = [
            LogVariable("pm.vbat", f, lambda: float(s().vbat_v[0])),
            LogVariable("pm.batteryLevel", u8, lambda: int(round(100 * float(self.plant.battery.soc[0])))),
            LogVariable("pm.state", i8, lambda: self.pm_state),
            LogVariable("range.zrange", u16, lambda: float(s().zrange_mm[0])),
            LogVariable("motion.deltaX", i16, lambda: float(s().flow_dx[0])),
            LogVariable("motion.deltaY", i16, lambda: float(s().flow_dy[0])),
            LogVariable("motion.squal", u8, lambda: float(s().flow_squal[0])),
            LogVariable("gyro.x", f, lambda: 0.0),
            LogVariable("gyro.y", f, lambda: 0.0),
            LogVariable("gyro.z", f, lambda: float(s().gyro_z_dps[0])),
            LogVariable("acc.x", f, lambda: float(s().acc_x_g[0])),
            LogVariable("acc.y", f, lambda: float(s().acc_y_g[0])),
            LogVariable("acc.z", f, lambda: float(s().acc_z_g[0])),
            LogVariable("stateEstimate.z", f, lambda: float(min(s().zrange_mm[0], 4000)) / 1000.0),
            LogVariable(
                "supervisor.info", u16, lambda: (1 if not self.watchdog_tripped else 0) | (2 if self.armed else 0)
            ),
            LogVariable("beavis.seq", u16, lambda: self.last_seq),
            LogVariable("beavis.watchdog", u8, lambda: int(self.watchdog_tripped)),
        ]
        v += [LogVariable(f"motor.m{i + 1}", u16, partial(self._motor_pwm, i)) for i in range(4)]
        # Simulation only: ground truth for tests. The station never asks for these.
        v += [LogVariable(f"sim.{axis}", f, partial(self._true_position, i)) for i, axis in enumerate("xyz")]
        return v

    def _motor_pwm(self, i: int) -> float:
        return int(self.pwm[i])

    def _true_position(self, axis: int) -> float:
        return float(self.plant.pos[0, axis])

    def _param_table(self) -> list[Param]:
        p = self.plant.p
        return [
            Param("motorPowerSet.enable", 0x08, "<B", 0),
            *[Param(f"motorPowerSet.m{i}", 0x09, "<H", 0) for i in range(1, 5)],
            Param("pm.lowVoltage", 0x06, "<f", p.low_voltage_v),
            Param("pm.criticalLowVoltage", 0x06, "<f", p.critical_voltage_v),
            Param("beavis.watchdogMs", EXTENDED | 0x09, "<H", 300, persistent=True),
            Param("firmware.revision0", READ_ONLY | 0x0A, "<I", FIRMWARE_VERSION),
        ]

    def param(self, name: str) -> float:
        return self.params[name]

    @property
    def pm_state(self) -> int:
        """0 ok, 3 low, 4 shut down, judged on the filtered voltage: full throttle sags a 300 mAh
        cell by over a volt for as long as it lasts, and that is not an empty battery."""
        v = self.vbat_filtered
        if v <= self.param("pm.criticalLowVoltage"):
            return PM_SHUTDOWN
        return PM_LOW if v <= self.param("pm.lowVoltage") else PM_OK

    # --- packets -----------------------------------------------------------------------------
    def handle(self, port: int, channel: int, payload: bytes) -> list[Reply]:
        """Replies to one incoming packet; malformed requests get errno replies or nothing."""
        with self.lock:
            try:
                return self.ports.handle(port, channel, payload)
            except (ProtocolError, struct.error, IndexError):
                return []

    def _app(self, d: bytes) -> list[Reply]:
        msg = app.decode(d)
        if isinstance(msg, app.MotorCommand):
            self.last_seq = msg.seq
            self.last_command_tick = self.ticks
            self.last_command_at = time.monotonic()
            self._command_times.append(self.last_command_at)
            self.watchdog_tripped = False
            if msg.flags & app.MotorCommand.FLAG_EMERGENCY:
                self.armed = False
            self._commanded = np.array(msg.pwm, dtype=float)
            return []
        if isinstance(msg, app.Arm | app.Disarm | app.EmergencyStop):
            self.armed = isinstance(msg, app.Arm) and self.pm_state != PM_SHUTDOWN
            self.last_seq = msg.seq
        elif isinstance(msg, app.FaultInject):
            h = self.plant.motors.health
            if msg.motor == 0:
                h[:] = 1.0
            else:
                h[0, msg.motor - 1] = msg.health
        return [(Port.PLATFORM, PlatformChannel.APP, self.status().encode())]

    # --- the emulated world (test rigs; never reachable over the radio) -------------------------
    def inject_gust(self, vx_mps: float, vy_mps: float, duration_s: float) -> None:
        """A 1 - cos gust starting now."""
        with self.lock:
            w = self.plant.wind
            w.cfg = replace(w.cfg, scripted=w.cfg.scripted + (Gust(self.plant.t, duration_s, (vx_mps, vy_mps, 0.0)),))

    def inject_obstacle(self, box: Box) -> None:
        """A box under the vehicle's path (the paper's acrylic sheet, a warm roof); its appearing and
        removal times count from now."""
        with self.lock:
            t = self.plant.t
            placed = replace(box, appears_s=t + box.appears_s, removed_s=t + box.removed_s)
            self.plant.terrain = Terrain(self.plant.terrain.boxes + (placed,), self.plant.terrain.floor_c)

    def truth(self) -> SimTruth:
        """True position, the PWM the motors get, and whether the vehicle is armed."""
        with self.lock:
            return SimTruth(tuple(float(v) for v in self.plant.pos[0]), tuple(int(v) for v in self.pwm), self.armed)

    def last_command_at_before(self, t: float) -> float:
        """Arrival time of the last MotorCommand received before monotonic time t."""
        with self.lock:
            return max((x for x in self._command_times if x <= t), default=0.0)

    def status(self) -> app.VehicleStatus:
        mask = int(sum(1 << i for i in range(4) if self.plant.motors.health[0, i] > 0))
        return app.VehicleStatus(int(self.armed), int(self.watchdog_tripped), mask, self.last_seq, FIRMWARE_VERSION)

    # --- time ----------------------------------------------------------------------------------
    def tick(self) -> list[Reply]:
        """Advance 10 ms: safety logic, motors, plant, and the log data that falls due."""
        with self.lock:
            self.ticks += 1
            self._safety()
            if self.param("motorPowerSet.enable") and self.armed:  # stock-firmware path: motors from params
                wanted = np.array([self.param(f"motorPowerSet.m{i}") for i in range(1, 5)], dtype=float)
            else:
                wanted = self._commanded
            self.pwm = wanted if self.armed else np.zeros(4)
            self.sample = self.plant.step(self.pwm[None, :], TICK_S)
            for sink in self.pose_sinks:
                sink(self.plant.t, self.plant.pos[0], float(self.plant.psi[0]))
            self.vbat_filtered += (float(self.plant.battery.voltage_v[0]) - self.vbat_filtered) * (
                TICK_S / VBAT_FILTER_S
            )
            out = self.log.tick(int(self.ticks * TICK_S * 1000))
            out += self._thermal()
            out += self.console.drain()
            out += [(Port.PARAM, ParamChannel.MISC, push) for push in self.params.pushes]
            self.params.pushes.clear()
            return out

    def _thermal(self) -> list[Reply]:
        """A frame every 1 / rate_hz, its chunks spread over the ticks that follow (no burst)."""
        if self.camera is not None and self.ticks % self._thermal_every == 0:
            frame = self.camera.capture(self.plant.pos[0], float(self.plant.psi[0]), self.plant.terrain, self.plant.t)
            self._thermal_out.extend(c.encode() for c in app.thermal_chunks(self.thermal_frames, frame))
            self.thermal_frames += 1
        n = min(len(self._thermal_out), THERMAL_CHUNKS_PER_TICK)
        return [(Port.PLATFORM, PlatformChannel.APP, self._thermal_out.popleft()) for _ in range(n)]

    def _safety(self) -> None:
        """The watchdog and the battery: what stops the motors whatever the host says."""
        # The watchdog counts whole ticks from the tick a command arrived in: it stops the
        # motors 290..300 ms after the last command (one tick of resolution, never late).
        watchdog_ticks = round(self.param("beavis.watchdogMs") / 1000.0 / TICK_S)
        if self.ticks - self.last_command_tick >= watchdog_ticks and self._commanded.any():
            self.watchdog_tripped = True
            self.watchdog_tripped_at = time.monotonic()
            self._commanded = np.zeros(4)
        state = self.pm_state
        if state == PM_SHUTDOWN:  # critical battery: motors off, the stock motor override too
            self.armed = False
            self.params.set_here("motorPowerSet.enable", 0)
        if state == PM_LOW and not self._warned_low:
            self._warned_low = True
            self.console.say(b"WARNING: battery low\n")


def run_clock(fw: Firmware, stop: threading.Event, outputs: list[Callable[[Reply], None]]) -> None:
    """Tick the firmware at 100 Hz of wall time until `stop`, handing what it emits to every
    transport (one clock per vehicle, however many links it is reachable on)."""
    due = time.monotonic()
    while not stop.is_set():
        due += TICK_S
        for reply in fw.tick():
            for out in outputs:
                out(reply)
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -0.5:  # fell far behind (a paused process): do not try to catch up
            due = time.monotonic()
