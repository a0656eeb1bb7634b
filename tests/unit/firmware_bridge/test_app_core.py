"""The BEAVIS app's C core, through its host library: the layouts it reads and writes are
protocols/appchannel.py's, and no packet of any length or type crashes it."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_bridge import app_core
from firmware_bridge.app_core import AppCore
from protocols import appchannel as app
from protocols.errors import ProtocolError

COMMANDS = (app.MotorCommand, app.Arm, app.Disarm, app.EmergencyStop, app.FaultInject)


def _replies(core: AppCore) -> list[app.AppMessage]:
    return [app.decode(p) for p in core.packets()]


def test_every_command_is_read_as_the_station_writes_it() -> None:
    core = AppCore()
    core.tick(10, 0)
    core.receive(app.Arm(7).encode(), 10)
    (status,) = _replies(core)
    assert status == app.StatusReply(1, 0, 0x0F, 7, 0x0100)
    core.receive(app.MotorCommand(9, 0, 1000, 20000, 30000, 65535).encode(), 20)
    core.tick(30, 0)
    assert list(core.view.motors) == [1000, 20000, 30000, 65535] and core.view.last_seq == 9
    assert _replies(core) == []  # a motor command has no answer
    core.receive(app.FaultInject(2, 0.25).encode(), 30)
    assert _replies(core) == [app.StatusReply(1, 0, 0x0F, 9, 0x0100)]  # a quarter of its thrust: still runs
    core.tick(40, 0)
    assert core.view.motors[1] == 10000  # sqrt(0.25) of the PWM: a quarter of the thrust
    core.receive(app.FaultInject(3, 0.0).encode(), 40)
    assert _replies(core)[0].motor_enable_mask == 0b1011  # type: ignore[union-attr]
    core.receive(app.FaultInject(0, 1.0).encode(), 40)
    assert _replies(core)[0].motor_enable_mask == 0x0F  # type: ignore[union-attr]
    core.receive(app.MotorCommand(10, app.MotorCommand.FLAG_EMERGENCY, 1, 1, 1, 1).encode(), 50)
    core.tick(60, 0)
    assert not core.view.armed and not any(core.view.motors)
    for stop in (app.Disarm(11), app.EmergencyStop(12)):
        core.receive(app.Arm(1).encode(), 70)
        core.receive(stop.encode(), 70)
        assert _replies(core)[-1] == app.StatusReply(0, 0, 0x0F, stop.seq, 0x0100)


def test_a_command_one_byte_short_or_long_is_counted_and_ignored() -> None:
    core = AppCore()
    examples = [app.MotorCommand(1, 0, 5, 5, 5, 5), app.Arm(2), app.Disarm(3), app.EmergencyStop(4),
                app.FaultInject(1, 0.5)]
    for n, msg in enumerate(examples):
        wire = msg.encode()
        core.receive(wire[:-1], 0)
        core.receive(wire + b"\0", 0)
        assert core.view.malformed == 2 * (n + 1) and not core.view.armed
    assert core.packets() == [] and core.view.last_seq == 0


def test_a_shut_down_battery_refuses_arming_and_stops_the_override() -> None:
    core = AppCore()
    core.receive(app.Arm(1).encode(), 0)
    core.tick(10, 4)
    assert not core.view.armed and core.view.stop_override
    core.receive(app.Arm(2).encode(), 10)
    assert not core.view.armed
    core.tick(20, 3)
    core.tick(30, 3)
    assert core.console() == b"WARNING: battery low\n" and not core.view.stop_override


def test_the_watchdog_stops_the_motors_after_its_time_and_a_command_restarts_them() -> None:
    core = AppCore()
    core.set_watchdog_ms(150)
    core.receive(app.Arm(1).encode(), 0)
    core.receive(app.MotorCommand(2, 0, 9, 9, 9, 9).encode(), 100)
    core.tick(240, 0)
    assert core.view.motors[0] == 9 and not core.view.watchdog_tripped
    core.tick(250, 0)
    assert core.view.watchdog_tripped and not any(core.view.motors) and core.view.armed
    core.receive(app.MotorCommand(3, 0, 8, 8, 8, 8).encode(), 260)
    core.tick(270, 0)
    assert not core.view.watchdog_tripped and core.view.motors[0] == 8


def test_a_frame_is_encoded_byte_for_byte_as_the_station_reads_it(rng: np.random.Generator) -> None:
    core = AppCore()
    scenes = [18.0 + 4.0 * rng.standard_normal(app.THERMAL_SHAPE), np.full(app.THERMAL_SHAPE, 21.0),
              np.linspace(-40.0, 300.0, 768).reshape(app.THERMAL_SHAPE)]  # (a span past 127.5 C: clipped)
    for scene in scenes:
        frame = scene.astype(np.float32)
        python = b"".join(c.payload for c in app.thermal_chunks(0, frame.astype(float)))
        assert core.encode_frame(frame) == python
    broken = np.full(app.THERMAL_SHAPE, 20.0, dtype=np.float32)
    broken[3, 4] = np.nan
    assert core.encode_frame(broken) == b""  # no made-up temperatures


def _python_accepts(data: bytes) -> app.AppMessage | None:
    try:
        msg = app.decode(data)
    except ProtocolError:
        return None
    return msg if isinstance(msg, COMMANDS) else None


@settings(max_examples=600, deadline=None, database=None)
@given(st.lists(st.binary(min_size=0, max_size=40) | st.builds(lambda t, b: bytes([t]) + b, st.integers(0, 6) |
                                                                 st.sampled_from([0x10, 0x20]), st.binary(max_size=12)),
                min_size=1, max_size=20))
def test_fuzzed_packets_are_taken_exactly_when_the_station_could_have_sent_them(packets: list[bytes]) -> None:
    core = AppCore()
    for i, data in enumerate(packets):
        before = core.view.malformed
        core.receive(data, 10 * i)
        core.tick(10 * i + 5, 0)
        msg = _python_accepts(data)
        assert core.view.malformed == before + (msg is None), data.hex()
        if isinstance(msg, app.MotorCommand | app.Arm | app.Disarm | app.EmergencyStop):
            assert core.view.last_seq == msg.seq
        replies = _replies(core)  # everything it sends decodes
        assert len(replies) == int(msg is not None and not isinstance(msg, app.MotorCommand))
    assert all(0 <= m <= 0xFFFF for m in core.view.motors)


def test_the_status_layout_is_the_stations() -> None:
    core = AppCore()
    core.receive(app.Arm(0xBEEF).encode(), 0)
    (wire,) = core.packets()
    assert len(wire) == 1 + struct.calcsize("<" + app.StatusReply._FMT) and wire[0] == app.StatusReply.TYPE
    assert app.decode(wire) == app.StatusReply(1, 0, 0x0F, 0xBEEF, 0x0100)


def test_the_thermal_states_are_the_apps() -> None:
    header = (Path(app_core.__file__).parent / "app" / "src" / "thermal.h").read_text()
    in_c = {name: int(value) for name, value in re.findall(r"BEAVIS_THERMAL_(\w+) = (\d+),?", header)}
    assert in_c == {s.name: s.value for s in app.ThermalState}

