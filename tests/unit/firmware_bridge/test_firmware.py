"""The emulated firmware's vehicle-side rules, driven through its CRTP interface."""

from __future__ import annotations

import struct

import numpy as np

from firmware_bridge.firmware import Firmware
from firmware_bridge.terrain import Box, Terrain
from protocols import appchannel as app
from protocols.crtp import Port


def _param_id(fw: Firmware, name: str) -> int:
    return next(i for i, p in enumerate(fw.params.items) if p.name == name)


def _write(fw: Firmware, name: str, fmt: str, value) -> None:
    ident = _param_id(fw, name)
    assert fw.handle(Port.PARAM, 2, struct.pack("<H", ident) + struct.pack(fmt, value))


def test_motors_run_only_while_armed_and_stop_with_the_watchdog() -> None:
    fw = Firmware()
    fw.handle(Port.PLATFORM, 2, app.MotorCommand(1, 0, 40000, 40000, 40000, 40000).encode())
    fw.tick()
    assert not fw.pwm.any()  # not armed
    fw.handle(Port.PLATFORM, 2, app.Arm(2).encode())
    fw.handle(Port.PLATFORM, 2, app.MotorCommand(3, 0, 40000, 40000, 40000, 40000).encode())
    fw.tick()
    assert fw.pwm.tolist() == [40000] * 4
    for _ in range(31):  # 310 ms without a command: past the 300 ms watchdog
        fw.tick()
    assert fw.watchdog_tripped and not fw.pwm.any()


def test_the_stock_firmware_path_drives_motors_from_params() -> None:
    fw = Firmware()
    fw.handle(Port.PLATFORM, 2, app.Arm(1).encode())
    _write(fw, "motorPowerSet.m2", "<H", 30000)
    _write(fw, "motorPowerSet.enable", "<B", 1)
    fw.tick()
    assert fw.pwm.tolist() == [0, 30000, 0, 0]


def test_a_critical_battery_stops_the_motors_and_tells_the_host() -> None:
    fw = Firmware(soc=0.0)  # an empty cell: below the critical voltage
    fw.vbat_filtered = 2.9
    fw.handle(Port.PLATFORM, 2, app.Arm(1).encode())
    _write(fw, "motorPowerSet.enable", "<B", 1)
    out = fw.tick()
    assert fw.pm_state == 4 and not fw.armed and not fw.pwm.any()
    pushes = [p for port, ch, p in out if port == Port.PARAM and ch == 3]
    assert pushes and pushes[0][0] == 1  # misc value-updated: motorPowerSet.enable is 0 again
    assert struct.unpack("<H", pushes[0][1:3])[0] == _param_id(fw, "motorPowerSet.enable")


def test_errno_replies_for_bad_log_requests() -> None:
    fw = Firmware()
    assert fw.handle(Port.LOG, 1, bytes([3, 9, 10])) == [(Port.LOG, 1, bytes([3, 9, 2]))]  # start unknown: ENOENT
    ident = 0
    entry = bytes([0x77]) + struct.pack("<H", ident)  # float stored, float fetched (4 bytes)
    assert fw.handle(Port.LOG, 1, bytes([6, 1]) + entry * 6)[0][2][2] == 0
    assert fw.handle(Port.LOG, 1, bytes([7, 1]) + entry * 2)[0][2][2] == 7  # 32 bytes > 26: E2BIG
    assert fw.handle(Port.LOG, 1, bytes([6, 1]) + entry)[0][2][2] == 17  # EEXIST
    assert fw.handle(Port.LOG, 1, bytes([6, 2]) + struct.pack("<BH", 0x77, 999))[0][2][2] == 2  # no such variable


def test_a_read_only_param_takes_no_write() -> None:
    fw = Firmware()
    ident = _param_id(fw, "firmware.revision0")
    assert fw.handle(Port.PARAM, 2, struct.pack("<HI", ident, 7)) == []


def _thermal_chunks(replies: list[tuple[int, int, bytes]]) -> list[app.ThermalFrameChunk]:
    msgs = [app.decode(p) for port, ch, p in replies if port == Port.PLATFORM and ch == 2]
    return [m for m in msgs if isinstance(m, app.ThermalFrameChunk)]


def test_the_thermal_camera_sends_4_frames_a_second_a_few_chunks_a_tick() -> None:
    fw = Firmware(seed=1)
    r = app.ThermalReassembler()
    frames, most = [], 0
    for _ in range(320):  # 3.2 s: the 12th frame, taken at 3 s, is out 19 ticks later
        chunks = _thermal_chunks(fw.tick())
        most = max(most, len(chunks))
        frames += [f for f in (r.feed(c) for c in chunks) if f is not None]
    assert len(frames) == 12 and most <= 2 and r.dropped == 0
    assert [f[0] for f in frames] == list(range(12))
    assert all(abs(float(np.median(f[1])) - 21.0) < 0.5 for f in frames)  # the room's floor
    assert not any(_thermal_chunks(Firmware(seed=1, thermal=False).tick()) for _ in range(100))


def test_the_camera_sees_a_warm_patch_where_it_lies_and_a_roof_nearer() -> None:
    camera = Firmware(seed=2).camera
    assert camera is not None
    ahead = Terrain([Box(0.2, 0.6, -0.2, 0.2, 0.0, temp_c=45.0)])  # on the floor, ahead of the vehicle
    frame = camera.capture(np.array([0.0, 0.0, 1.5]), 0.0, ahead, 1.0)
    hot = frame > 33.0
    rows, cols = np.nonzero(hot)
    assert 6 <= rows.min() and rows.max() <= 9 and 14 <= cols.min() and cols.max() <= 17  # front half, centred
    turned = camera.capture(np.array([0.0, 0.0, 1.5]), np.pi / 2, ahead, 1.0)  # nose to +y: the patch is on the right
    assert np.nonzero(turned > 33.0)[1].min() >= 16
    # A roof 1 m up, the same size, is nearer the camera and fills more pixels.
    roof = camera.capture(np.array([0.0, 0.0, 1.5]), 0.0, Terrain([Box(0.2, 0.6, -0.2, 0.2, 1.0, temp_c=45.0)]), 1.0)
    assert (roof > 33.0).sum() > 2 * hot.sum()
    assert np.std(frame[:, :10]) < 0.7  # far from the patch, the sensor's noise alone (0.5 C)


def _console(replies: list[tuple[int, int, bytes]]) -> bytes:
    return b"".join(p for port, _ch, p in replies if port == Port.CONSOLE)


def test_a_camera_that_answers_garbage_is_said_once_and_the_vehicle_flies_on() -> None:
    fw = Firmware(seed=3)
    assert fw.sensor is not None
    fw.sensor.break_eeprom("random")
    fw.handle(Port.PLATFORM, 2, app.Arm(1).encode())
    said, chunks = b"", []
    for i in range(500):  # 5 s: the app tries the camera again every 2 s
        fw.handle(Port.PLATFORM, 2, app.MotorCommand(i + 2, 0, 20000, 20000, 20000, 20000).encode())
        out = fw.tick()
        said += _console(out)
        chunks += _thermal_chunks(out)
    assert said.count(b"thermal camera") == 1 and b"EEPROM" in said
    assert fw.app.view.thermal == app.ThermalState.BAD_EEPROM and not chunks  # no made-up temperatures
    assert fw.pwm.tolist() == [20000] * 4  # and it flies on
    fw.sensor.present = False
    for _ in range(300):
        said = _console(fw.tick())
        if said:
            break
    assert b"no answer on I2C" in said and fw.app.view.thermal == app.ThermalState.I2C_ERROR


def test_a_stuck_camera_is_said_once_and_its_frames_come_back_when_it_does() -> None:
    fw = Firmware(seed=4)
    assert fw.sensor is not None
    for _ in range(100):
        fw.tick()
    assert fw.app.view.thermal == app.ThermalState.OK and fw.thermal_frames >= 3
    fw.sensor.freeze()
    said = b"".join(_console(fw.tick()) for _ in range(400))
    frames = fw.thermal_frames
    assert said.count(b"stuck") == 1 and fw.app.view.thermal == app.ThermalState.STUCK
    fw.sensor.thaw()
    for _ in range(400):  # (re-configured within 2 s of the last try)
        fw.tick()
    assert fw.app.view.thermal == app.ThermalState.OK and fw.thermal_frames > frames


def test_a_block_split_as_cflib_splits_it_is_taken_whole() -> None:
    fw = Firmware(thermal=False)
    entry = bytes([0x22]) + struct.pack("<H", _log_id(fw, "beavis.seq"))  # u16 stored, u16 fetched
    # cflib fills a create packet to 30 bytes: nine entries and the next one's type byte, which it sends again.
    assert fw.handle(Port.LOG, 1, bytes([6, 3]) + entry * 9 + entry[:1])[0][2][2] == 0
    assert fw.handle(Port.LOG, 1, bytes([7, 3]) + entry)[0][2][2] == 0
    assert len(fw.log.blocks[3].variables) == 10


def _log_id(fw: Firmware, name: str) -> int:
    return next(i for i, v in enumerate(fw.log.variables) if v.name == name)
