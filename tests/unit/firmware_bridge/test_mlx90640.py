"""The app's MLX90640 driver (firmware_bridge/app/src/thermal.c and mlx90640.c, through the host
library) against the emulated camera (firmware_bridge/mlx90640.py) and against an independent
implementation of the datasheet's arithmetic, the Adafruit CircuitPython port of Melexis's
reference driver (PyPI `adafruit-circuitpython-mlx90640`).

The vehicle computes its temperatures on board, in C, and the emulator's sensor is that
arithmetic run backwards: a test of the two against each other alone could pass with both
wrong in the same way, so the C is also held to the Melexis port on the very registers it read.
Then what a broken camera does (a garbage EEPROM, no answer, no new data, the same data again)
and a bus answering garbage: the driver says so in its state and never sends a frame it made up.
"""

from __future__ import annotations

import importlib
import struct
import types
from dataclasses import replace
from functools import cache
from typing import Literal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_bridge import mlx90640 as mlx
from firmware_bridge.app_core import AppCore
from firmware_bridge.mlx90640 import Calibration, Mlx90640
from protocols.appchannel import ThermalState

CONTROL = 0x1E01  # what the driver writes: chess pattern, 19-bit ADC, 8 Hz (a subpage each 125 ms), both subpages
PERIOD_MS = 125
STUCK_MS, RETRY_MS = 1000, 2000  # thermal.h: BEAVIS_THERMAL_STUCK_MS, BEAVIS_THERMAL_RETRY_MS
SHAPE = (mlx.ROWS, mlx.COLS)


class _Camera:
    """An app and its camera on one clock: `step` is the driver's turn `ms` later, `subpage` the
    part finishing a subpage and the driver then taking it."""

    def __init__(self, device: Mlx90640 | _Recorder | _Garbage) -> None:
        self.device = device
        self.core = AppCore(device)
        self.now = 0
        self.core.camera_step(self.now)  # the first step configures it

    @property
    def state(self) -> ThermalState:
        return ThermalState(self.core.view.thermal)

    @property
    def frames(self) -> int:
        return int(self.core.view.frames)

    def step(self, ms: int = PERIOD_MS) -> None:
        self.now += ms
        self.core.camera_step(self.now)

    def subpage(self, part: Mlx90640, scene: np.ndarray, ta_c: float = 25.0, vdd_v: float = 3.3) -> None:
        part.measure(scene, ta_c=ta_c, vdd_v=vdd_v)
        self.step()

    def frame(self, part: Mlx90640, scene: np.ndarray, ta_c: float = 25.0, vdd_v: float = 3.3) -> np.ndarray:
        """Both subpages of `scene`: the driver's whole frame."""
        frames = self.frames
        self.subpage(part, scene, ta_c, vdd_v)
        assert self.frames == frames
        self.subpage(part, scene, ta_c, vdd_v)
        assert self.state == ThermalState.OK and self.frames == frames + 1
        return self.core.camera_celsius()


def _room(rng: np.random.Generator) -> np.ndarray:
    room = rng.uniform(20.0, 25.0, SHAPE)
    room[8:14, 10:18] = 45.0  # a person, or a motor
    return room


@pytest.mark.parametrize("wide", [True, False], ids=["BAB-110deg", "BAA-55deg"])
def test_the_driver_gives_back_the_scene_the_camera_sees(rng: np.random.Generator, wide: bool) -> None:
    part = Mlx90640(Calibration.typical(rng, wide=wide), rng)
    cam = _Camera(part)
    assert cam.state == ThermalState.STARTING and part.control == CONTROL and part.subpage_period_s == 0.125
    worst = 0.0
    # (the die at 25 C on 3.3 V, warmer on a sagging supply, cold on a high one)
    for ta_c, vdd_v, scene in ((25.0, 3.3, rng.uniform(10.0, 60.0, SHAPE)), (40.0, 3.2, rng.uniform(10.0, 60.0, SHAPE)),
                               (5.0, 3.4, _room(rng))):
        celsius = cam.frame(part, scene, ta_c, vdd_v)
        worst = max(worst, float(np.abs(celsius - scene).max()))
    assert cam.frames == 3
    # The words are whole ADC counts: half a count of 19 bits is up to ~0.1 C on the BAB's dim corners. Measured
    # over 21 parts (seeds 0..19 and this one's): at most 0.096 C (BAB, 0.079 here) and 0.027 C (BAA).
    assert worst < 0.15, worst


# --- the Melexis port as the oracle ----------------------------------------------------------------------------


class _Recorder:
    """The part, with each RAM read the driver makes kept (the words and the subpage the status said)."""

    def __init__(self, part: Mlx90640) -> None:
        self.part = part
        self.rams: list[tuple[np.ndarray, int]] = []

    def read(self, reg: int, n: int) -> np.ndarray:
        words = self.part.read(reg, n)
        if reg == mlx.RAM_ADDR:
            self.rams.append((words.copy(), self.part.status & 0x7))
        return words

    def write(self, reg: int, word: int) -> None:
        self.part.write(reg, word)


class _Replay:
    """The registers the C driver read, played to the Melexis port: its EEPROM and control word, and the
    subpages in order. The port clears the status, reads it back, reads the RAM, reads the status again
    (no new subpage may have come meanwhile) and reads the control register last: the next subpage comes
    then."""

    def __init__(self, eeprom: np.ndarray, control: int, rams: list[tuple[np.ndarray, int]]) -> None:
        self.eeprom, self.control, self.rams = eeprom, control, list(rams)
        self.status = 0
        self._next()

    def _next(self) -> None:
        if self.rams:
            self.ram, subpage = self.rams.pop(0)
            self.status = mlx.STATUS_NEW_DATA | subpage

    def read(self, reg: int, n: int) -> np.ndarray:
        if reg == mlx.EEPROM_ADDR and n == mlx.EEPROM_WORDS:
            return self.eeprom
        if reg == mlx.RAM_ADDR and n == mlx.RAM_WORDS:
            return self.ram
        if reg == mlx.STATUS_REG and n == 1:
            return np.array([self.status], dtype=np.uint16)
        if reg == mlx.CONTROL_REG and n == 1:
            if not self.status & mlx.STATUS_NEW_DATA:
                self._next()
            return np.array([self.control], dtype=np.uint16)
        raise AssertionError(f"the port read {n} words at 0x{reg:04X}")

    def write(self, reg: int, word: int) -> None:
        if reg == mlx.STATUS_REG and not word & mlx.STATUS_NEW_DATA:
            self.status &= ~mlx.STATUS_NEW_DATA


class _Bus:
    """The part of CircuitPython's busio.I2C that the port uses: 16-bit big-endian registers and words."""

    def __init__(self, device: _Replay) -> None:
        self.device = device

    def try_lock(self) -> bool:
        return True

    def unlock(self) -> None:
        pass

    def writeto(self, address: int, buf: bytes | bytearray, *, start: int = 0, end: int | None = None) -> None:
        data = bytes(buf[start:end])
        if data:  # (an empty write is the probe for the address)
            reg, word = struct.unpack(">HH", data)
            self.device.write(reg, word)

    def writeto_then_readfrom(self, address: int, out_buffer: bytes | bytearray, in_buffer: bytearray, *,
                              out_start: int = 0, out_end: int | None = None, in_start: int = 0,
                              in_end: int | None = None) -> None:
        (reg,) = struct.unpack(">H", bytes(out_buffer[out_start:out_end]))
        n = ((len(in_buffer) if in_end is None else in_end) - in_start) // 2
        in_buffer[in_start:in_start + 2 * n] = np.asarray(self.device.read(reg, n), dtype=">u2").tobytes()


def _melexis_frame(monkeypatch: pytest.MonkeyPatch, device: _Replay) -> np.ndarray:
    """A frame as the port computes it (emissivity 0.95 and reflected temperature Ta - 8 C, as the app's)."""
    # (pip install adafruit-circuitpython-mlx90640, the test extras'; it has no type stubs: imported by name)
    port = importlib.import_module("adafruit_mlx90640")
    monkeypatch.setattr(port, "time", types.SimpleNamespace(sleep=lambda _s: None))  # 1 ms after each write
    # the deviating pixels are lists of its class, appended to by each instance
    monkeypatch.setattr(port.MLX90640, "brokenPixels", [])
    monkeypatch.setattr(port.MLX90640, "outlierPixels", [])
    out = [0.0] * mlx.PIXELS
    port.MLX90640(_Bus(device)).getFrame(out)
    return np.array(out).reshape(SHAPE)


@pytest.mark.parametrize(("wide", "equal_cp_alphas", "bound"), [
    (True, False, 0.01),
    (False, True, 0.01),
    # The BAA's TGC is 1: mlx90640.c takes the compensation pixel alpha of the pixel's own subpage (as the datasheet's
    # worked example does), Melexis's driver the mean of the two, which differ by 7/128 here. Measured over 11
    # parts: at most 0.055 C.
    (False, False, 0.1),
], ids=["BAB-TGC0", "BAA-equal-CP-alphas", "BAA-as-drawn"])
def test_the_driver_agrees_with_melexis_on_the_same_registers(
        rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch, wide: bool, equal_cp_alphas: bool,
        bound: float) -> None:
    cal = Calibration.typical(rng, wide=wide)
    if equal_cp_alphas:
        cal = replace(cal, cp_alpha=(cal.cp_alpha[0], cal.cp_alpha[0]))
    part = Mlx90640(cal, rng)
    recorder = _Recorder(part)
    cam = _Camera(recorder)
    worst = 0.0
    for ta_c, scene in ((25.0, rng.uniform(10.0, 60.0, SHAPE)), (31.0, _room(rng)), (35.0, rng.uniform(0, 100, SHAPE))):
        ours = cam.frame(part, scene, ta_c)
        theirs = _melexis_frame(monkeypatch, _Replay(part.eeprom, part.control, recorder.rams[-2:]))
        worst = max(worst, float(np.abs(ours - theirs).max()))
        if cal.tgc == 0.0:  # the emulated part is the port's too (where the two ways of 11.2.2.7 agree)
            assert np.abs(theirs - scene).max() < 0.15
    # Measured over 11 parts: at most 0.0012 C (BAB; the port keeps 1/alpha in 16 bits, the C a float) and 0.0014 C
    # (BAA, equal CP alphas: the C also divides by the emissivity before taking the TGC term off, as 11.2.2.5.4 and
    # 11.2.2.7 are ordered, the port after).
    assert worst < bound, worst


# --- a broken camera -------------------------------------------------------------------------------------------


def _unchanged(cam: _Camera, celsius: np.ndarray, frames: int) -> bool:
    return cam.frames == frames and np.array_equal(cam.core.camera_celsius(), celsius)


def test_a_garbage_eeprom_is_refused_and_no_frame_made(rng: np.random.Generator) -> None:
    part = Mlx90640(Calibration.typical(rng), rng)
    scene = rng.uniform(10.0, 60.0, SHAPE)
    kinds: tuple[Literal["zeros", "ones", "random"], ...] = ("zeros", "ones", "random", "random", "random")
    for kind in kinds:
        part.break_eeprom(kind)
        cam = _Camera(part)
        assert cam.state == ThermalState.BAD_EEPROM, kind
        for _ in range(5 * RETRY_MS // PERIOD_MS):  # the driver reads the EEPROM again every 2 s: no better
            cam.subpage(part, scene)
            assert cam.state == ThermalState.BAD_EEPROM and _unchanged(cam, np.zeros(SHAPE), 0), kind
        assert part.control == mlx.CONTROL_DEFAULT  # and it never set the camera up
    assert b"EEPROM holds no calibration" in cam.core.console()


def test_an_absent_camera_is_an_i2c_error_and_one_unplugged_comes_back(rng: np.random.Generator) -> None:
    part = Mlx90640(Calibration.typical(rng), rng)
    part.present = False
    cam = _Camera(part)
    assert cam.state == ThermalState.I2C_ERROR
    for _ in range(3):
        cam.step(RETRY_MS)
        assert cam.state == ThermalState.I2C_ERROR and _unchanged(cam, np.zeros(SHAPE), 0)
    part.present = True
    cam.step(RETRY_MS)
    assert cam.state == ThermalState.STARTING
    celsius = cam.frame(part, rng.uniform(10.0, 60.0, SHAPE))
    part.present = False  # unplugged in flight: the last frame stays the last
    for _ in range(20):
        cam.subpage(part, rng.uniform(10.0, 60.0, SHAPE))
        assert cam.state == ThermalState.I2C_ERROR and _unchanged(cam, celsius, 1)
    part.present = True
    cam.step(RETRY_MS)  # set up afresh
    scene = _room(rng)
    assert np.abs(cam.frame(part, scene) - scene).max() < 0.15


def test_a_camera_that_stops_is_stuck_after_a_second_and_comes_back(rng: np.random.Generator) -> None:
    part = Mlx90640(Calibration.typical(rng), rng)
    cam = _Camera(part)
    celsius = cam.frame(part, rng.uniform(10.0, 60.0, SHAPE))
    part.freeze()  # no new data from now on
    last = cam.now
    cam.step(STUCK_MS - 1)
    assert cam.state == ThermalState.OK
    cam.step(1)
    assert cam.state == ThermalState.STUCK and _unchanged(cam, celsius, 1)
    for _ in range(RETRY_MS // PERIOD_MS - 1):  # the part still says nothing new
        cam.subpage(part, rng.uniform(10.0, 60.0, SHAPE))
        assert cam.state == ThermalState.STUCK and _unchanged(cam, celsius, 1)
    part.write(mlx.CONTROL_REG, mlx.CONTROL_DEFAULT)  # (as a part that reset itself would be)
    cam.step(last + STUCK_MS + RETRY_MS - cam.now)
    assert cam.state == ThermalState.STARTING and part.control == CONTROL  # it is set up afresh
    cam.step(STUCK_MS)
    assert cam.state == ThermalState.STUCK and _unchanged(cam, celsius, 1)
    part.thaw()
    scene = _room(rng)
    assert np.abs(cam.frame(part, scene) - scene).max() < 0.15 and cam.frames == 2


def test_a_camera_repeating_its_last_data_is_stuck(rng: np.random.Generator) -> None:
    part = Mlx90640(Calibration.typical(rng), rng)
    cam = _Camera(part)
    celsius = cam.frame(part, rng.uniform(10.0, 60.0, SHAPE))
    part.freeze(repeat=True)  # new data flagged, over the same RAM
    states = []
    for _ in range(16):
        cam.subpage(part, rng.uniform(10.0, 60.0, SHAPE))
        states.append(cam.state)
        assert _unchanged(cam, celsius, 1)
    # The first stale subpage (the RAM last read for subpage 1, now flagged as subpage 0) is taken once: its
    # subpage 0 pixels are still the last ones measured, so the temperatures are the same. The next is the same RAM
    # as that subpage's last: stuck.
    assert states == [ThermalState.OK] + [ThermalState.STUCK] * 15, states
    part.thaw()
    scene = _room(rng)
    assert np.abs(cam.frame(part, scene) - scene).max() < 0.15 and cam.frames == 2


# --- a bus answering garbage -----------------------------------------------------------------------------------


@cache
def _real_images() -> tuple[np.ndarray, np.ndarray]:
    """A real part's EEPROM and a RAM image of it measuring a room (fixed: Hypothesis draws the rest)."""
    rng = np.random.default_rng(90640)
    part = Mlx90640(Calibration.typical(rng), rng)
    part.write(mlx.CONTROL_REG, CONTROL)
    room = _room(rng)
    part.measure(room)
    part.measure(room)
    return part.eeprom.copy(), part.ram.copy()


# What of the device is a real part's (its EEPROM, so that the garbage reaches the subpage arithmetic; its RAM
# with random words written over some of it; its status, saying a new subpage each time, the two in turn), or
# its EEPROM with random words over some of it: the rest is random words.
GARBAGE_MODES = ("", "eeprom", "eeprom ram", "eeprom ram status", "spliced-eeprom ram status")


class _Garbage:
    """A device answering random words to every read (and, at random, no answer at all), but for what its
    mode (GARBAGE_MODES) makes a real part's."""

    def __init__(self, seed: int, mode: str, fail: float, spliced: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.real = set(mode.split())
        self.fail, self.spliced = fail, spliced
        self.subpage = 0

    def _random(self, n: int) -> np.ndarray:
        return self.rng.integers(0, 0x10000, n).astype(np.uint16)

    def read(self, reg: int, n: int) -> np.ndarray:
        if self.rng.random() < self.fail:
            raise OSError("no acknowledge")
        eeprom, ram = _real_images()
        if reg == mlx.STATUS_REG and "status" in self.real:
            self.subpage ^= 1
            return np.array([mlx.STATUS_NEW_DATA | self.subpage], dtype=np.uint16)
        if reg == mlx.EEPROM_ADDR and self.real & {"eeprom", "spliced-eeprom"}:
            words, splice = eeprom.copy(), "spliced-eeprom" in self.real
        elif reg == mlx.RAM_ADDR and "ram" in self.real:
            words, splice = ram.copy(), True
        else:
            return self._random(n)
        if splice:
            words[self.rng.integers(0, n, self.spliced)] = self._random(self.spliced)
        return words

    def write(self, reg: int, word: int) -> None:
        if self.rng.random() < self.fail:
            raise OSError("no acknowledge")


@settings(max_examples=200, deadline=None, database=None)
@given(seed=st.integers(0, 2**32 - 1), mode=st.sampled_from(GARBAGE_MODES), fail=st.sampled_from([0.0, 0.02, 0.2]),
       spliced=st.integers(1, 4) | st.integers(5, 64))
def test_a_bus_answering_garbage_never_gives_a_frame_of_non_finite_temperatures(
        seed: int, mode: str, fail: float, spliced: int) -> None:
    device = _Garbage(seed, mode, fail, spliced)
    cam = _Camera(device)
    for gap in device.rng.choice([0, PERIOD_MS, PERIOD_MS, PERIOD_MS, STUCK_MS, RETRY_MS], 30):
        frames = cam.frames
        cam.step(int(gap))
        assert cam.frames in (frames, frames + 1)
        celsius = cam.core.camera_celsius()
        # A frame sent, or the driver saying its frames are good: the app's encoder refuses a non-finite frame
        # anyway, so the frame count alone would miss a driver passing one as whole (its state would stay OK).
        if cam.frames > frames or cam.state == ThermalState.OK:
            assert np.isfinite(celsius).all(), (seed, mode, fail, spliced)


def test_the_app_sends_one_whole_frame_in_thermEvery() -> None:
    """`beavis.thermEvery` k: of the whole frames the driver makes, one in k goes to the radio
    (0 counts as 1, above 8 as 8); the driver itself reads every subpage as before."""
    rng = np.random.default_rng(3)
    scene = _room(rng)
    sent = {}
    for every in (0, 1, 2, 3, 20):
        part = Mlx90640(Calibration.typical(rng), rng)
        cam = _Camera(part)
        cam.core.set_thermal_every(every)
        for _ in range(48):  # 24 whole frames
            cam.subpage(part, scene)
        assert cam.state == ThermalState.OK
        sent[every] = cam.frames
    assert sent[0] == sent[1] == 24
    assert (sent[2], sent[3], sent[20]) == (12, 8, 3)
