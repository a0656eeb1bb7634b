"""The emulated BEAVIS firmware: what a Crazyflie running the BEAVIS app answers on each CRTP port,
around the simulated plant stepped in real time.

One object per port, as cflib splits them (link, platform, console, log, param, mem, app). `handle`
takes one incoming packet and returns the replies; `tick` advances the plant by 10 ms and returns the
log data due. The transport (UDP, serial) lives elsewhere and only moves bytes.
"""

from __future__ import annotations

import errno
import struct
import threading
import time
import zlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.wind import Gust, WindConfig
from protocols import appchannel as app
from protocols.crtp import LinkChannel, PlatformChannel, Port
from protocols.errors import ProtocolError
from protocols.logblocks import FORMAT, LogType

PROTOCOL_VERSION = 11  # log/param TOC v2 (>= 4) and extended param types v2 (>= 11)
FIRMWARE_VERSION = 0x0100  # BEAVIS app 1.0
TICK_S = 0.01
VBAT_FILTER_S = 5.0
Reply = tuple[int, int, bytes]  # port, channel, payload
_INT_RANGE = {LogType.U8: (0, 255), LogType.U16: (0, 65535), LogType.U32: (0, 2**32 - 1), LogType.I8: (-128, 127),
              LogType.I16: (-32768, 32767), LogType.I32: (-(2**31), 2**31 - 1)}


@dataclass
class _Var:
    name: str
    type: LogType
    get: Callable[[], float]


@dataclass
class _Param:
    name: str
    type_byte: int  # low nibble type, 0x10 extended, 0x40 read-only
    fmt: str
    value: float
    persistent: bool = False


@dataclass
class _Block:
    variables: list[tuple[int, LogType]] = field(default_factory=list)  # (toc id, fetch type)
    period_ticks: int = 0
    started: bool = False
    countdown: int = 0

    def size(self) -> int:
        return sum(struct.calcsize(FORMAT[t]) for _, t in self.variables)


class Firmware:
    """State of one emulated vehicle; thread-safe (`handle` from the transport, `tick` from the clock)."""

    MAX_BLOCKS = 16
    MAX_VARIABLES = 128

    def __init__(self, seed: int = 0, wind: WindConfig | None = None, soc: float = 1.0) -> None:
        self.lock = threading.Lock()
        self.plant = Plant(1, seed=seed, wind=wind, soc=soc, faults=FaultPlan.none(1))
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
        self.blocks: dict[int, _Block] = {}
        self.console_out: list[bytes] = []
        self._greeted = False
        self._warned_low = False
        self._commanded = np.zeros(4)  # the last MotorCommand's PWM
        self._pushes: list[bytes] = []  # param value-updated packets to send
        self.vbat_filtered = float(self.plant.battery.voltage_v[0])
        self._vars = self._log_table()
        self._params = self._param_table()
        self._log_crc = zlib.crc32("".join(f"{v.name}:{int(v.type)}" for v in self._vars).encode())
        self._param_crc = zlib.crc32("".join(f"{p.name}:{p.type_byte}" for p in self._params).encode())

    # --- tables ------------------------------------------------------------------------------
    def _log_table(self) -> list[_Var]:
        s = lambda: self.sample  # noqa: E731 - the latest sensor sample
        f, u8, u16, i8, i16 = LogType.FLOAT, LogType.U8, LogType.U16, LogType.I8, LogType.I16
        v = [
            _Var("pm.vbat", f, lambda: float(s().vbat_v[0])),
            _Var("pm.batteryLevel", u8, lambda: int(round(100 * float(self.plant.battery.soc[0])))),
            _Var("pm.state", i8, lambda: self.pm_state),
            _Var("range.zrange", u16, lambda: int(min(s().zrange_mm[0], 65535))),
            _Var("motion.deltaX", i16, lambda: int(np.clip(s().flow_dx[0], -32768, 32767))),
            _Var("motion.deltaY", i16, lambda: int(np.clip(s().flow_dy[0], -32768, 32767))),
            _Var("motion.squal", u8, lambda: int(np.clip(s().flow_squal[0], 0, 255))),
            _Var("gyro.x", f, lambda: 0.0),
            _Var("gyro.y", f, lambda: 0.0),
            _Var("gyro.z", f, lambda: float(s().gyro_z_dps[0])),
            _Var("acc.x", f, lambda: float(s().acc_x_g[0])),
            _Var("acc.y", f, lambda: float(s().acc_y_g[0])),
            _Var("acc.z", f, lambda: float(s().acc_z_g[0])),
            _Var("stateEstimate.z", f, lambda: float(min(s().zrange_mm[0], 4000)) / 1000.0),
            _Var("supervisor.info", u16, lambda: (1 if not self.watchdog_tripped else 0) | (2 if self.armed else 0)),
            _Var("beavis.seq", u16, lambda: self.last_seq),
            _Var("beavis.watchdog", u8, lambda: int(self.watchdog_tripped)),
        ]
        v += [_Var(f"motor.m{i + 1}", u16, lambda i=i: int(self.pwm[i])) for i in range(4)]
        # Simulation only: ground truth for tests. The station never asks for these.
        v += [_Var(f"sim.{axis}", f, lambda i=i: float(self.plant.pos[0, i])) for i, axis in enumerate("xyz")]
        return v

    def _param_table(self) -> list[_Param]:
        p = self.plant.p
        return [
            _Param("motorPowerSet.enable", 0x08, "<B", 0),
            *[_Param(f"motorPowerSet.m{i}", 0x09, "<H", 0) for i in range(1, 5)],
            _Param("pm.lowVoltage", 0x06, "<f", p.low_voltage_v),
            _Param("pm.criticalLowVoltage", 0x06, "<f", p.critical_voltage_v),
            _Param("beavis.watchdogMs", 0x19, "<H", 300, persistent=True),  # extended: persistent
            _Param("firmware.revision0", 0x4A, "<I", FIRMWARE_VERSION),  # read-only
        ]

    def param(self, name: str) -> float:
        return next(p.value for p in self._params if p.name == name)

    def _set_param_here(self, name: str, value: float) -> None:
        """The vehicle changes one of its params: the host hears it (misc value-updated push)."""
        ident, p = next((i, p) for i, p in enumerate(self._params) if p.name == name)
        if p.value != value:
            p.value = value
            self._pushes.append(struct.pack("<BH", 1, ident) + struct.pack(p.fmt, value))

    @property
    def pm_state(self) -> int:
        """0 ok, 3 low, 4 shut down, judged on the filtered voltage: full throttle sags a 300 mAh
        cell by over a volt for as long as it lasts, and that is not an empty battery."""
        v = self.vbat_filtered
        if v <= self.param("pm.criticalLowVoltage"):
            return 4  # shut down
        return 3 if v <= self.param("pm.lowVoltage") else 0

    # --- packets -----------------------------------------------------------------------------
    def handle(self, port: int, channel: int, payload: bytes) -> list[Reply]:
        """Replies to one incoming packet; malformed requests get errno replies or nothing."""
        with self.lock:
            try:
                return self._dispatch(port, channel, payload)
            except (ProtocolError, struct.error, IndexError):
                return []

    def _dispatch(self, port: int, channel: int, d: bytes) -> list[Reply]:
        if port == Port.LINK:
            if channel == LinkChannel.SOURCE:
                if not self._greeted:  # the boot banner, for the first client to connect
                    self._greeted = True
                    self.console_out.append(b"BEAVIS emulated firmware 1.0\n")
                return [(Port.LINK, LinkChannel.SOURCE, b"Bitcraze Crazyflie")]
            if channel == LinkChannel.ECHO:
                return [(Port.LINK, LinkChannel.ECHO, d)]
            return []  # sink, null
        if port == Port.PLATFORM:
            if channel == PlatformChannel.VERSION and d[:1] == b"\x00":
                return [(Port.PLATFORM, PlatformChannel.VERSION, bytes([0, PROTOCOL_VERSION]))]
            if channel == PlatformChannel.APP:
                return self._app(d)
            return []
        if port == Port.LOG:
            return self._log(channel, d)
        if port == Port.PARAM:
            return self._param(channel, d)
        if port == Port.MEM and channel == 0 and d[:1] == b"\x01":
            return [(Port.MEM, 0, bytes([1, 0]))]  # no memories
        return []

    def _toc(self, port: int, d: bytes, items: list, crc: int, item: Callable[[int], bytes], limits: bytes) -> list[Reply]:
        if d[0] == 3:  # TOC info v2
            return [(port, 0, struct.pack("<BHI", 3, len(items), crc) + limits)]
        if d[0] == 2:  # TOC item v2
            ident = struct.unpack("<H", d[1:3])[0]
            if ident >= len(items):
                return []
            return [(port, 0, struct.pack("<BH", 2, ident) + item(ident))]
        return []

    def _log(self, channel: int, d: bytes) -> list[Reply]:
        if channel == 0:
            def item(i: int) -> bytes:
                group, name = self._vars[i].name.split(".")
                return bytes([int(self._vars[i].type)]) + group.encode() + b"\0" + name.encode() + b"\0"
            return self._toc(Port.LOG, d, self._vars, self._log_crc, item, bytes([self.MAX_BLOCKS, self.MAX_VARIABLES]))
        if channel != 1:
            return []
        cmd = d[0]
        if cmd == 5:  # reset
            self.blocks.clear()
            return [(Port.LOG, 1, bytes([5, 0, 0]))]
        block_id = d[1]
        if cmd in (6, 7):  # create / append v2
            if cmd == 6 and block_id in self.blocks:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.EEXIST]))]
            if cmd == 7 and block_id not in self.blocks:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.ENOENT]))]
            if cmd == 6 and len(self.blocks) >= self.MAX_BLOCKS:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.ENOMEM]))]
            entries = d[2:]
            if len(entries) % 3:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.EINVAL]))]
            new = []
            for k in range(0, len(entries), 3):
                type_byte, ident = entries[k], struct.unpack("<H", entries[k + 1:k + 3])[0]
                fetch = type_byte & 0x0F
                if ident >= len(self._vars) or fetch not in FORMAT.keys():
                    return [(Port.LOG, 1, bytes([cmd, block_id, errno.ENOENT]))]
                new.append((ident, LogType(fetch)))
            block = self.blocks.get(block_id, _Block())
            total = sum(len(b.variables) for b in self.blocks.values()) + len(new)
            trial = _Block(block.variables + new)
            if trial.size() > 26:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.E2BIG]))]
            if total > self.MAX_VARIABLES:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.ENOMEM]))]
            block.variables = trial.variables
            self.blocks[block_id] = block
            return [(Port.LOG, 1, bytes([cmd, block_id, 0]))]
        block = self.blocks.get(block_id)
        if block is None:
            return [(Port.LOG, 1, bytes([cmd, block_id, errno.ENOENT]))]
        if cmd == 3:  # start, period in 10 ms units
            period = d[2] if len(d) > 2 else 0
            if period < 1:
                return [(Port.LOG, 1, bytes([cmd, block_id, errno.EINVAL]))]
            block.period_ticks, block.started, block.countdown = period, True, period
            return [(Port.LOG, 1, bytes([cmd, block_id, 0]))]
        if cmd == 4:
            block.started = False
            return [(Port.LOG, 1, bytes([cmd, block_id, 0]))]
        if cmd == 2:
            del self.blocks[block_id]
            return [(Port.LOG, 1, bytes([cmd, block_id, 0]))]
        return [(Port.LOG, 1, bytes([cmd, block_id, errno.ENOENT]))]

    def _param(self, channel: int, d: bytes) -> list[Reply]:
        if channel == 0:
            def item(i: int) -> bytes:
                group, name = self._params[i].name.split(".")
                return bytes([self._params[i].type_byte]) + group.encode() + b"\0" + name.encode() + b"\0"
            return self._toc(Port.PARAM, d, self._params, self._param_crc, item, b"")
        if channel == 1:  # read: [id] -> [id, status, value]
            ident = struct.unpack("<H", d[:2])[0]
            if ident >= len(self._params):
                return [(Port.PARAM, 1, d[:2] + bytes([errno.ENOENT]))]
            p = self._params[ident]
            return [(Port.PARAM, 1, d[:2] + b"\0" + struct.pack(p.fmt, p.value))]
        if channel == 2:  # write: [id, value] -> echo; read-only params get no reply
            ident = struct.unpack("<H", d[:2])[0]
            if ident >= len(self._params) or self._params[ident].type_byte & 0x40:
                return []
            p = self._params[ident]
            (value,) = struct.unpack(p.fmt, d[2:2 + struct.calcsize(p.fmt)])
            p.value = value
            return [(Port.PARAM, 2, d[:2] + struct.pack(p.fmt, value))]
        if channel == 3 and d[0] == 7:  # extended type v2
            ident = struct.unpack("<H", d[1:3])[0]
            if ident >= len(self._params):
                return [(Port.PARAM, 3, d[:3] + bytes([errno.ENOENT]))]
            return [(Port.PARAM, 3, d[:3] + bytes([0, 1 if self._params[ident].persistent else 0]))]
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
            self.armed = isinstance(msg, app.Arm) and self.pm_state != 4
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

    def inject_obstacle(self, x_min: float, x_max: float, y_min: float, y_max: float, top_m: float, duration_s: float) -> None:
        """A box under the vehicle's path (the paper's acrylic sheet), from now for duration_s."""
        with self.lock:
            t = self.plant.t
            self.plant.terrain = Terrain(self.plant.terrain.boxes + (Box(x_min, x_max, y_min, y_max, top_m, t, t + duration_s),))

    def truth(self) -> tuple[tuple[float, float, float], tuple[int, int, int, int], bool]:
        """True position, the PWM the motors get, and whether the vehicle is armed."""
        with self.lock:
            return tuple(float(v) for v in self.plant.pos[0]), tuple(int(v) for v in self.pwm), self.armed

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
            # The watchdog counts whole ticks from the tick a command arrived in: it stops the
            # motors 290..300 ms after the last command (one tick of resolution, never late).
            watchdog_ticks = round(self.param("beavis.watchdogMs") / 1000.0 / TICK_S)
            if self.ticks - self.last_command_tick >= watchdog_ticks and self._commanded.any():
                self.watchdog_tripped = True
                self.watchdog_tripped_at = time.monotonic()
                self._commanded = np.zeros(4)
            state = self.pm_state
            if state == 4:  # critical battery: motors off, the stock motor override too
                self.armed = False
                self._set_param_here("motorPowerSet.enable", 0)
            if state == 3 and not self._warned_low:
                self._warned_low = True
                self.console_out.append(b"WARNING: battery low\n")
            if self.param("motorPowerSet.enable") and self.armed:  # stock-firmware path: motors from params
                wanted = np.array([self.param(f"motorPowerSet.m{i}") for i in range(1, 5)], dtype=float)
            else:
                wanted = self._commanded
            self.pwm = wanted if self.armed else np.zeros(4)
            self.sample = self.plant.step(self.pwm[None, :], TICK_S)
            self.vbat_filtered += (float(self.plant.battery.voltage_v[0]) - self.vbat_filtered) * (TICK_S / VBAT_FILTER_S)
            out: list[Reply] = []
            stamp = int(self.ticks * TICK_S * 1000) & 0xFFFFFF
            for block_id, block in self.blocks.items():
                if not block.started:
                    continue
                block.countdown -= 1
                if block.countdown > 0:
                    continue
                block.countdown = block.period_ticks
                body = b"".join(struct.pack("<" + FORMAT[t], self._value(i, t)) for i, t in block.variables)
                out.append((Port.LOG, 2, bytes([block_id]) + stamp.to_bytes(3, "little") + body))
            while self.console_out:
                out.append((Port.CONSOLE, 0, self.console_out.pop(0)[:30]))
            while self._pushes:
                out.append((Port.PARAM, 3, self._pushes.pop(0)))
            return out

    def _value(self, ident: int, fetch: LogType) -> float:
        """The variable converted to the fetch type, as the firmware converts (ints saturate)."""
        x = self._vars[ident].get()
        if fetch in (LogType.FLOAT, LogType.FP16):
            return float(np.clip(x, -65504.0, 65504.0)) if fetch == LogType.FP16 else float(x)
        lo, hi = _INT_RANGE[fetch]
        return int(min(max(int(x), lo), hi))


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
