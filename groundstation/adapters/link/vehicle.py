"""The vehicle link: cflib under the hood (radio://, udp://, serial://), with what cflib lacks for a ground
station: its own connect timeout (cflib waits for ever on a silent peer), the telemetry log blocks
set up from protocols.logblocks, typed messages on the bus, and sequenced motor commands.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig

from groundstation.adapters.link import params
from groundstation.adapters.link.arrivals import ArrivalClock
from groundstation.adapters.link.errors import LinkError
from groundstation.adapters.link.health import LinkCounters
from groundstation.core.bus import Bus
from groundstation.core.config import LINK_TIMEOUT_S
from protocols import appchannel as app
from protocols.errors import ProtocolError
from protocols.logblocks import CTYPE, FAST, SLOW, Layout
from protocols.messages import AppHealth, LinkEvent, Telemetry, ThermalFrame, VehicleStatus
from protocols.status import ParamInfo

SUPERVISOR_ARMED = 0x2  # supervisor.info's "is armed" bit
FROZEN_S = 0.1  # a supervisor poll (every 20 ms) this late: the process itself was not running
HEALTH_PERIOD_S = 1.0


class VehicleLink:
    """One vehicle behind cflib; publishes Telemetry and VehicleStatus, sends MotorCommands."""

    def __init__(self, bus: Bus, cache_dir: str | None = None, lost_after_s: float = LINK_TIMEOUT_S,
                 retry_timeout_s: float = 0.4, backoff_max_s: float = 0.25) -> None:
        self.bus = bus
        self.cache_dir = cache_dir
        self.lost_after_s = lost_after_s
        # An attempt in flight when the link returns, a backoff, then the connect itself: the
        # worst case back is retry_timeout_s + backoff_max_s + a cached-TOC connect (< 1 s).
        self.retry_timeout_s = retry_timeout_s
        self.backoff_max_s = backoff_max_s
        self.cf: Crazyflie | None = None
        self.uri = ""
        self.seq = 0
        self.connected = False
        self._vbat = 0.0
        self._armed = False  # as the vehicle's supervisor.info says (10 Hz)
        self._armed_known = threading.Event()
        self._app_health: tuple[int, int] | None = None  # (beavis.malformed, beavis.thermal) last published
        self._lock = threading.Lock()
        self._blocks: list[LogConfig] = []
        self._arrivals = ArrivalClock()
        self._closing = threading.Event()
        self._supervisor: threading.Thread | None = None
        self._closers: list[threading.Thread] = []
        self._traffic = LinkCounters()
        self._thermal = app.ThermalReassembler()
        self._thermal_started: tuple[int, int] = (-1, 0)  # (frame id, when its first chunk came)

    def open(self, uri: str, timeout_s: float = 10.0) -> None:
        """Connect, read the TOCs and start the log blocks (LinkError past timeout_s); from then on
        a supervisor notices silence, reports the link lost and reconnects with backoff."""
        self.uri = uri
        self._connect(timeout_s)
        self._closing.clear()
        self._supervisor = threading.Thread(target=self._supervise, name="link-supervisor", daemon=True)
        self._supervisor.start()

    def _connect(self, timeout_s: float) -> None:
        uri = self.uri
        cflib.crtp.init_drivers(enable_serial_driver=True)
        cf = Crazyflie(rw_cache=self.cache_dir)
        ready = threading.Event()
        failed: list[str] = []
        cf.fully_connected.add_callback(lambda _uri: ready.set())

        def on_failed(_uri: str, msg: str) -> None:
            failed.append(msg)
            ready.set()

        cf.connection_failed.add_callback(on_failed)
        cf.connection_lost.add_callback(lambda _uri, msg: self._event(False, f"lost: {msg}"))
        cf.appchannel.packet_received.add_callback(self._on_app)
        self._arrivals.reset()
        cf.open_link(uri)
        self._arrivals.watch(cf.link)
        if not ready.wait(timeout_s) or failed:
            self._close_later(cf)
            raise LinkError(f"could not connect to {uri}: {failed[0] if failed else f'no answer within {timeout_s} s'}")
        self.cf = cf
        self._arrivals.reset()
        self._traffic.reconnected()
        self._thermal = app.ThermalReassembler()  # (a frame half-sent before a reconnect is not this one's)
        self._blocks = [self._start_block(cf, FAST, 10, self._on_fast), self._start_block(cf, SLOW, 100, self._on_slow)]
        self.connected = True
        self._event(True, "connected")

    def _supervise(self) -> None:
        backoff, next_health = 0.1, time.monotonic() + HEALTH_PERIOD_S
        prev = woke = time.monotonic()  # woke: when this process last came back from being frozen
        while not self._closing.wait(0.02):
            now = time.monotonic()
            if now - prev > FROZEN_S:
                woke = now
            prev = now
            if now >= next_health:
                next_health += HEALTH_PERIOD_S
                self.bus.publish(self._traffic.report(self.uri, self.connected))
            # Silence is judged from when packets arrived, not from when cflib's callbacks got to
            # them (arrivals.py). After this process was frozen (swapped out, descheduled, a stalled
            # VM), packets queued in the socket have not been read yet: give them FROZEN_S too.
            silent = now - self._arrivals.last
            if self.connected and silent > self.lost_after_s and now - woke > FROZEN_S:
                self.connected = False
                self._event(False, f"nothing from the vehicle for {silent:.2f} s")
                self._drop_cf()
                backoff = 0.1
            if not self.connected and not self._closing.is_set():
                try:
                    self._connect(self.retry_timeout_s)
                except LinkError:
                    self._closing.wait(backoff)
                    backoff = min(2 * backoff, self.backoff_max_s)

    def _drop_cf(self, wait: bool = False) -> None:
        cf, self.cf = self.cf, None
        if cf is not None:
            if wait:
                cf.close_link()
            else:
                self._close_later(cf)

    def _close_later(self, cf: Crazyflie) -> None:
        """Close a dead connection without waiting: cflib's close joins its packet thread for up
        to a second, time a reconnect should not lose. close() waits for these."""
        closer = threading.Thread(target=cf.close_link, name="link-closer", daemon=True)
        closer.start()
        self._closers = [t for t in self._closers if t.is_alive()] + [closer]

    @staticmethod
    def _start_block(cf: Crazyflie, layout: Layout, period_ms: int,
                     callback: Callable[[int, dict[str, Any]], None]) -> LogConfig:
        block = LogConfig(layout.name, period_in_ms=period_ms)
        for v in layout.variables:
            block.add_variable(v.name, CTYPE[v.fetch])
        block.data_received_cb.add_callback(lambda ts, data, _conf: callback(ts, data))
        cf.log.add_config(block)
        block.start()
        return block

    def _on_slow(self, ts: int, d: dict[str, Any]) -> None:
        self._vbat = float(d["pm.vbat"])
        self._armed = bool(int(d["supervisor.info"]) & SUPERVISOR_ARMED)
        self._armed_known.set()
        app_health = (int(d["beavis.malformed"]), int(d["beavis.thermal"]))
        if app_health != self._app_health:
            self._app_health = app_health
            self.bus.publish(AppHealth(t_ns=time.monotonic_ns(), malformed=app_health[0], thermal_state=app_health[1],
                                       thermal=app.ThermalState.name_of(app_health[1])))
        self._traffic.received(1 + 4 + SLOW.size)

    def _on_fast(self, ts: int, d: dict[str, Any]) -> None:
        now = time.monotonic_ns()
        self._traffic.received(1 + 4 + FAST.size)
        self._traffic.sample(ts, d["beavis.seq"], now)
        self.bus.publish(Telemetry(t_ns=now, t_vehicle_ms=ts, gyro_z_dps=d["gyro.z"], acc_x_g=d["acc.x"],
                                   acc_y_g=d["acc.y"], acc_z_g=d["acc.z"], zrange_mm=d["range.zrange"],
                                   flow_dx=d["motion.deltaX"], flow_dy=d["motion.deltaY"], flow_squal=d["motion.squal"],
                                   vbat_v=self._vbat, last_seq=d["beavis.seq"]))

    def _on_app(self, data: bytes) -> None:
        self._traffic.received(1 + len(data))
        try:
            msg = app.decode(bytes(data))
        except ProtocolError:
            return
        if isinstance(msg, app.ThermalFrameChunk):
            self._on_thermal(msg)
        elif isinstance(msg, app.StatusReply):
            self.bus.publish(VehicleStatus(t_ns=time.monotonic_ns(), armed=msg.armed,
                                           watchdog_tripped=msg.watchdog_tripped,
                                           motor_enable_mask=msg.motor_enable_mask, last_seq=msg.last_seq,
                                           firmware_version=msg.firmware_version))

    def _on_thermal(self, chunk: app.ThermalFrameChunk) -> None:
        now = time.monotonic_ns()
        if chunk.index == 0:
            self._thermal_started = (chunk.frame_id, now)
        whole = self._thermal.feed(chunk)
        if whole is None:
            return
        frame_id, celsius = whole
        rows, cols = celsius.shape
        pixels = tuple(round(float(v), 2) for v in celsius.flat)
        started_id, started = self._thermal_started
        self.bus.publish(ThermalFrame(t_ns=now, frame_id=frame_id, width=cols, height=rows,
                                      celsius=pixels, min_c=round(float(celsius.min()), 2),
                                      max_c=round(float(celsius.max()), 2), dropped=self._thermal.dropped,
                                      first_chunk_t_ns=started if started_id == frame_id else now))

    def _event(self, connected: bool, reason: str) -> None:
        now = time.monotonic_ns()
        self.bus.publish(LinkEvent(t_ns=now, uri=self.uri, connected=connected, reason=reason))
        health = self._traffic.changed(self.uri, connected, now)
        if health is not None:
            self.bus.publish(health)

    def _send(self, msg: app.AppMessage) -> None:
        cf = self.cf
        if cf is None:
            raise LinkError("the link is not open")
        cf.appchannel.send_packet(msg.encode())

    def _next_seq(self) -> int:
        with self._lock:
            self.seq = (self.seq + 1) & 0xFFFF
            return self.seq

    def send_motors(self, pwm: Sequence[float], flags: int = 0) -> int:
        """Send one MotorCommand; returns its sequence number. LinkError while the link is down."""
        if not self.connected:
            raise LinkError("the link is down")
        seq = self._next_seq()
        msg = app.MotorCommand(seq, flags, *(int(p) for p in pwm))
        self._send(msg)
        self._traffic.sent(1 + 12, seq)
        return seq

    def inject_fault(self, motor: int, health: float) -> None:
        """The emulated firmware's fault injection: motor 1..4 keeps `health` of its thrust (0 clears all)."""
        self._send(app.FaultInject(motor, float(health)))

    def _open_cf(self) -> Crazyflie:
        cf = self.cf
        if cf is None:
            raise LinkError("the link is not open")
        return cf

    def params(self) -> dict[str, ParamInfo]:
        """Every parameter in the vehicle's TOC: its last known value, C type and writability."""
        return params.read_all(self._open_cf())

    def set_param(self, name: str, value: float, timeout_s: float = 2.0) -> float:
        """Write a parameter and wait for the vehicle to confirm it; returns the value it took
        (params.ParamRefused for an unknown, read-only or out-of-range one, LinkError on no answer)."""
        return params.write(self._open_cf(), name, value, timeout_s)

    def wait_armed_state(self, timeout_s: float) -> bool:
        """Whether the vehicle says it is armed (False if it has not said within timeout_s)."""
        self._armed_known.wait(timeout_s)
        return self._armed

    def arm(self) -> None:
        self._send(app.Arm(self._next_seq()))

    def disarm(self) -> None:
        self._send(app.Disarm(self._next_seq()))

    def emergency_stop(self) -> None:
        self._send(app.EmergencyStop(self._next_seq()))

    def close(self) -> None:
        """Stop supervising and close; no thread or socket of ours or cflib's is left behind."""
        self._closing.set()
        if self._supervisor is not None:
            self._supervisor.join(timeout=2.0)
            self._supervisor = None
        was = self.cf is not None
        self._drop_cf(wait=True)
        for closer in self._closers:
            closer.join(timeout=3.0)
        self._closers = []
        self.connected = False
        if was:
            self._event(False, "closed")
