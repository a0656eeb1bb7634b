"""The emulated BEAVIS firmware: a Crazyflie running the BEAVIS app, around the simulated plant
stepped in real time.

What the app decides (its commands, the motor watchdog, arming, the battery's safety, the motor
disable, the thermal frames) is the app's C core, loaded as a library (`app_core`), as the real
vehicle runs it. What is Python is what a Crazyflie's stock firmware and its world are: the CRTP
ports in `ports/` (one handler each behind a router, as cflib splits them), the power manager,
the motors' override params, the emulated MLX90640 on the app's I2C bus, the plant and the clock.
`handle` takes one incoming packet and returns the replies; `tick` advances 10 ms and returns
what falls due. The transport (UDP, serial) lives elsewhere and only moves bytes.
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

from firmware_bridge.app_core import AppCore
from firmware_bridge.mlx90640 import Calibration, Mlx90640
from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.ports import Reply, Router
from firmware_bridge.ports.console import ConsolePort
from firmware_bridge.ports.link import LinkPort
from firmware_bridge.ports.log import LogPort, LogVariable
from firmware_bridge.ports.mem import MemPort
from firmware_bridge.ports.param import EXTENDED, READ_ONLY, Param, ParamPort, Params
from firmware_bridge.ports.platform import PlatformPort
from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.thermal import ThermalCamera
from firmware_bridge.wind import Gust, WindConfig
from firmware_bridge.world import terrain
from protocols.appchannel import MotorCommand
from protocols.control_lines import SimTruth
from protocols.crtp import ParamChannel, PlatformChannel, Port
from protocols.errors import ProtocolError
from protocols.logblocks import LogType
from protocols.world import World

PROTOCOL_VERSION = 11  # log/param TOC v2 (>= 4) and extended param types v2 (>= 11)
FIRMWARE_VERSION = 0x0100  # BEAVIS app 1.0 (the app's BEAVIS_FIRMWARE_VERSION)
TICK_S = 0.01
VBAT_FILTER_S = 5.0
PM_OK, PM_LOW, PM_SHUTDOWN = 0, 3, 4  # pm.state as the firmware reports it
CAMERA_DIE_C = 25.0  # the MLX90640's own temperature, which its reading compensates for


class Firmware:
    """State of one emulated vehicle; thread-safe (`handle` from the transport, `tick` from the clock)."""

    def __init__(self, seed: int = 0, wind: WindConfig | None = None, soc: float = 1.0, thermal: bool = True,
                 world: World | None = None, home_m: tuple[float, float] = (0.0, 0.0)) -> None:
        """`home_m`: where on the world's floor it is set down (a fleet's vehicles stand apart)."""
        self.lock = threading.Lock()
        self.plant = Plant(1, seed=seed, wind=wind, soc=soc, faults=FaultPlan.none(1),
                           terrain=None if world is None else terrain(world), start_pos=np.array([*home_m, 0.0]))
        self.sample = self.plant.step(np.zeros((1, 4)), TICK_S)
        self.ticks = 0
        self.pwm = np.zeros(4)  # what the motors are given
        self.watchdog_tripped_at: float | None = None  # monotonic time the watchdog last stopped the motors
        self._command_times: deque[float] = deque(maxlen=200)  # recent MotorCommand arrivals (watchdog tests)
        self.vbat_filtered = float(self.plant.battery.voltage_v[0])
        # The scene the camera sees, and the sensor on the app's I2C bus that measures it; both draw
        # their noise from generators of their own: the plant's stream stays the lockstep campaigns'.
        self.camera = ThermalCamera(np.random.default_rng([seed, 90640])) if thermal else None
        sensor_rng = np.random.default_rng([seed, 90641])
        self.sensor = Mlx90640(Calibration.typical(sensor_rng), sensor_rng) if thermal else None
        self._measured_t = 0.0  # when the sensor last finished a subpage
        self.app = AppCore(self.sensor)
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

    # --- what the app says of itself -----------------------------------------------------------
    @property
    def armed(self) -> bool:
        return bool(self.app.view.armed)

    @property
    def watchdog_tripped(self) -> bool:
        return bool(self.app.view.watchdog_tripped)

    @property
    def thermal_frames(self) -> int:
        return int(self.app.view.frames)

    # --- tables ------------------------------------------------------------------------------
    def _log_table(self) -> list[LogVariable]:
        s = lambda: self.sample  # noqa: E731 - the latest sensor sample
        v = lambda: self.app.view  # noqa: E731 - the app's variables
        f, u8, u16, u32, i8, i16 = LogType.FLOAT, LogType.U8, LogType.U16, LogType.U32, LogType.I8, LogType.I16
        table = [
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
            # The supervisor's: bit 0 "can be armed" (the watchdog has not stopped the motors), bit 1 "is armed".
            LogVariable("supervisor.info", u16, lambda: (0 if v().watchdog_tripped else 1) | (2 if v().armed else 0)),
            LogVariable("beavis.seq", u16, lambda: v().last_seq),
            LogVariable("beavis.watchdog", u8, lambda: v().watchdog_tripped),
            LogVariable("beavis.malformed", u32, lambda: v().malformed),
            LogVariable("beavis.thermal", u8, lambda: v().thermal),
        ]
        table += [LogVariable(f"motor.m{i + 1}", u16, partial(self._motor_pwm, i)) for i in range(4)]
        # Simulation only: ground truth for tests. The station never asks for these.
        table += [LogVariable(f"sim.{axis}", f, partial(self._true_position, i)) for i, axis in enumerate("xyz")]
        return table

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
            Param("beavis.watchdogMs", EXTENDED | 0x09, "<H", self.app.view.watchdog_ms, persistent=True),
            Param("beavis.thermEvery", EXTENDED | 0x08, "<B", self.app.view.thermal_every, persistent=True),
            Param("firmware.revision0", READ_ONLY | 0x0A, "<I", FIRMWARE_VERSION),
        ]

    def param(self, name: str) -> float:
        return self.params[name]

    @property
    def pm_state(self) -> int:
        """The power manager's: 0 ok, 3 low, 4 shut down, judged on the filtered voltage: full throttle
        sags a 300 mAh cell by over a volt for as long as it lasts, and that is not an empty battery."""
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
        """An app-channel packet, to the app; its answer (a StatusReply) goes back at once."""
        malformed = self.app.view.malformed
        self.app.receive(d, self.ticks * 10)
        if d[:1] == bytes([MotorCommand.TYPE]) and self.app.view.malformed == malformed:  # (for the watchdog tests)
            self._command_times.append(time.monotonic())
        return [(Port.PLATFORM, PlatformChannel.APP, p) for p in self.app.packets()]

    # --- the emulated world (test rigs; never reachable over the radio) -------------------------
    def break_camera(self, how: str) -> None:
        """The thermal camera broken as `sitl --thermal` says ("on" and "off" leave it as it is)."""
        if self.sensor is None:
            return
        if how == "no-answer":
            self.sensor.present = False
        elif how == "bad-eeprom":
            self.sensor.break_eeprom("random")
        elif how == "stuck":
            self.sensor.freeze()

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
            ground = self.plant.terrain.of(0)
            self.plant.terrain = Terrain(ground.boxes + (placed,), ground.floor_c)

    def truth(self) -> SimTruth:
        """True position, the PWM the motors get, and whether the vehicle is armed."""
        with self.lock:
            return SimTruth(tuple(float(v) for v in self.plant.pos[0]), tuple(int(v) for v in self.pwm), self.armed)

    def last_command_at_before(self, t: float) -> float:
        """Arrival time of the last MotorCommand received before monotonic time t."""
        with self.lock:
            return max((x for x in self._command_times if x <= t), default=0.0)

    # --- time ----------------------------------------------------------------------------------
    def tick(self) -> list[Reply]:
        """Advance 10 ms: the app's tick, the motors, the plant, the camera, and what falls due."""
        with self.lock:
            self.ticks += 1
            now_ms = self.ticks * 10
            self._app_tick(now_ms)
            self.sample = self.plant.step(self.pwm[None, :], TICK_S)
            for sink in self.pose_sinks:
                sink(self.plant.t, self.plant.pos[0], float(self.plant.psi[0]))
            self.vbat_filtered += (float(self.plant.battery.voltage_v[0]) - self.vbat_filtered) * (
                TICK_S / VBAT_FILTER_S
            )
            self._measure()
            self.app.camera_step(now_ms)
            out = self.log.tick(now_ms)
            out += [(Port.PLATFORM, PlatformChannel.APP, p) for p in self.app.packets()]
            self.console.say(self.app.console())
            out += self.console.drain()
            out += [(Port.PARAM, ParamChannel.MISC, push) for push in self.params.pushes]
            self.params.pushes.clear()
            return out

    def _app_tick(self, now_ms: int) -> None:
        """The app decides the motors; the stock firmware's override (motorPowerSet) wins while armed."""
        tripped = self.watchdog_tripped
        self.app.set_watchdog_ms(int(self.param("beavis.watchdogMs")))
        self.app.set_thermal_every(int(self.param("beavis.thermEvery")))
        self.app.tick(now_ms, self.pm_state)
        view = self.app.view
        if view.watchdog_tripped and not tripped:
            self.watchdog_tripped_at = time.monotonic()
        if view.stop_override:  # a shut-down battery: the app turns the override off too
            self.params.set_here("motorPowerSet.enable", 0)
        if self.param("motorPowerSet.enable") and view.armed:
            self.pwm = np.array([self.param(f"motorPowerSet.m{i}") for i in range(1, 5)], dtype=float)
        else:
            self.pwm = np.array(view.motors, dtype=float)

    def _measure(self) -> None:
        """The MLX90640 measures a subpage at the rate the app set it to, of the scene as it is then."""
        if self.camera is None or self.sensor is None:
            return
        if self.plant.t + 1e-9 < self._measured_t + self.sensor.subpage_period_s:
            return
        self._measured_t += self.sensor.subpage_period_s
        frame = self.camera.capture(self.plant.pos[0], float(self.plant.psi[0]), self.plant.terrain.of(0), self.plant.t)
        self.sensor.measure(frame, CAMERA_DIE_C)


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
