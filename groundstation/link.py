"""The vehicle link: cflib under the hood (radio://, udp://), with what cflib lacks for a ground
station: its own connect timeout (cflib waits for ever on a silent peer), the telemetry log blocks
set up from protocols.logblocks, typed messages on the bus, and sequenced motor commands.
"""

from __future__ import annotations

import threading
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig

from groundstation.bus import Bus
from protocols import appchannel as app
from protocols.errors import ProtocolError
from protocols.logblocks import FAST, SLOW, Layout, LogType
from protocols.messages import LinkEvent, Telemetry

# cflib's names for the fetch types.
_CFLIB_TYPE = {LogType.U8: "uint8_t", LogType.U16: "uint16_t", LogType.U32: "uint32_t", LogType.I8: "int8_t",
               LogType.I16: "int16_t", LogType.I32: "int32_t", LogType.FLOAT: "float", LogType.FP16: "FP16"}
STATUS_TOPIC = "/vehicle/status"


class LinkError(RuntimeError):
    """The vehicle could not be reached, or the link was lost."""


class VehicleLink:
    """One vehicle behind cflib; publishes Telemetry and VehicleStatus, sends MotorCommands."""

    def __init__(self, bus: Bus, cache_dir: str | None = None) -> None:
        self.bus = bus
        self.cache_dir = cache_dir
        self.cf: Crazyflie | None = None
        self.uri = ""
        self.seq = 0
        self._vbat = 0.0
        self._lock = threading.Lock()
        self._blocks: list[LogConfig] = []

    def open(self, uri: str, timeout_s: float = 10.0) -> None:
        """Connect, read the TOCs and start the log blocks; LinkError if that takes over timeout_s."""
        cflib.crtp.init_drivers()
        cf = Crazyflie(rw_cache=self.cache_dir)
        ready, failed = threading.Event(), []
        cf.fully_connected.add_callback(lambda _uri: ready.set())
        cf.connection_failed.add_callback(lambda _uri, msg: (failed.append(msg), ready.set()))
        cf.connection_lost.add_callback(lambda _uri, msg: self._event(False, f"lost: {msg}"))
        cf.appchannel.packet_received.add_callback(self._on_app)
        cf.open_link(uri)
        if not ready.wait(timeout_s) or failed:
            cf.close_link()
            raise LinkError(f"could not connect to {uri}: {failed[0] if failed else f'no answer within {timeout_s} s'}")
        self.cf, self.uri = cf, uri
        self._blocks = [self._start_block(FAST, 10, self._on_fast), self._start_block(SLOW, 100, self._on_slow)]
        self._event(True, "connected")

    def _start_block(self, layout: Layout, period_ms: int, callback) -> LogConfig:
        block = LogConfig(layout.name, period_in_ms=period_ms)
        for v in layout.variables:
            block.add_variable(v.name, _CFLIB_TYPE[v.fetch])
        block.data_received_cb.add_callback(lambda ts, data, _conf: callback(ts, data))
        self.cf.log.add_config(block)
        block.start()
        return block

    def _on_slow(self, ts: int, d: dict) -> None:
        self._vbat = float(d["pm.vbat"])

    def _on_fast(self, ts: int, d: dict) -> None:
        self.bus.publish(Telemetry(
            time.monotonic_ns(), ts, d["gyro.z"], d["acc.x"], d["acc.y"], d["acc.z"], d["range.zrange"],
            d["motion.deltaX"], d["motion.deltaY"], d["motion.squal"], self._vbat, d["beavis.seq"]))

    def _on_app(self, data: bytes) -> None:
        try:
            msg = app.decode(bytes(data))
        except ProtocolError:
            return
        if isinstance(msg, app.VehicleStatus):
            self.bus.publish(msg, STATUS_TOPIC)

    def _event(self, connected: bool, reason: str) -> None:
        self.bus.publish(LinkEvent(time.monotonic_ns(), self.uri, connected, reason))

    def _send(self, msg) -> None:
        cf = self.cf
        if cf is None:
            raise LinkError("the link is not open")
        cf.appchannel.send_packet(msg.encode())

    def _next_seq(self) -> int:
        with self._lock:
            self.seq = (self.seq + 1) & 0xFFFF
            return self.seq

    def send_motors(self, pwm, flags: int = 0) -> int:
        """Send one MotorCommand; returns its sequence number."""
        seq = self._next_seq()
        self._send(app.MotorCommand(seq, flags, *(int(p) for p in pwm)))
        return seq

    def arm(self) -> None:
        self._send(app.Arm(self._next_seq()))

    def disarm(self) -> None:
        self._send(app.Disarm(self._next_seq()))

    def close(self) -> None:
        cf, self.cf = self.cf, None
        if cf is not None:
            cf.close_link()
            self._event(False, "closed")
