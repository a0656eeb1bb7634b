"""The BEAVIS app's C core as the emulator runs it: the shared library built from the same sources
as the Crazyflie's image (firmware_bridge/app), loaded with ctypes.

The emulator drives it as the firmware does: each app-channel packet and each 10 ms tick go in
with the vehicle's clock, the emulated MLX90640 answers the camera driver's I2C reads, and the
packets and console text the app queues come out. Everything the app decides (commands, watchdog,
arming, the battery's safety, the motor disable, the thermal frames) is decided in C.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
from pathlib import Path
from typing import Protocol

import numpy as np

LIBRARY_ENV = "BEAVIS_APP_LIBRARY"  # another build of the same library (the sanitizers' one)
LIBRARY = Path(__file__).resolve().parent / "app" / "build" / "host" / "libbeavis.so"
MTU = 30
THERMAL_PIXELS = 32 * 24
CONSOLE_BYTES = 256

log = logging.getLogger(__name__)


class AppLibraryError(RuntimeError):
    """The host library is missing or is not the build this code reads."""


class I2cDevice(Protocol):
    """A device on the app's I2C bus, addressed by 16-bit registers of 16-bit words (the MLX90640)."""

    def read(self, reg: int, n: int) -> np.ndarray: ...

    def write(self, reg: int, word: int) -> None: ...


class View(ctypes.Structure):
    """What the emulator reads back from the app (host/beavis_host.c's `beavis_view`)."""

    _fields_ = [
        ("malformed", ctypes.c_uint32),
        ("frames", ctypes.c_uint32),
        ("outbox_dropped", ctypes.c_uint32),
        ("motors", ctypes.c_uint16 * 4),
        ("last_seq", ctypes.c_uint16),
        ("watchdog_ms", ctypes.c_uint16),
        ("armed", ctypes.c_uint8),
        ("watchdog_tripped", ctypes.c_uint8),
        ("stop_override", ctypes.c_uint8),
        ("thermal", ctypes.c_uint8),
        ("motor_mask", ctypes.c_uint8),
        ("thermal_every", ctypes.c_uint8),
    ]


_READ = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_uint16, ctypes.POINTER(ctypes.c_uint16),
                         ctypes.c_uint16)
_WRITE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_uint16, ctypes.c_uint16)


def library_path() -> Path:
    return Path(os.environ.get(LIBRARY_ENV) or LIBRARY)


@functools.cache
def _library(path: Path) -> ctypes.CDLL:
    if not path.exists():
        raise AppLibraryError(f"the BEAVIS app's host library {path} is not built: `make app` builds it "
                              "(`make run` and `make test` do too)")
    lib = ctypes.CDLL(str(path))
    p, u8, u16, u32, size = ctypes.c_void_p, ctypes.c_uint8, ctypes.c_uint16, ctypes.c_uint32, ctypes.c_size_t
    for name, args, result in (
        ("beavis_host_size", [], size), ("beavis_view_size", [], size),
        ("beavis_host_init", [p, ctypes.c_int, _READ, _WRITE], None),
        ("beavis_host_receive", [p, ctypes.c_char_p, size, u32], None),
        ("beavis_host_tick", [p, u32, u8], None),
        ("beavis_host_camera", [p, u32], None),
        ("beavis_host_next", [p, ctypes.c_char_p], size),
        ("beavis_host_console", [p, ctypes.c_char_p, size], size),
        ("beavis_host_set_watchdog_ms", [p, u16], None),
        ("beavis_host_set_thermal_every", [p, u8], None),
        ("beavis_host_encode", [p, ctypes.c_char_p], size),
        ("beavis_host_celsius", [p, p], None),
        ("beavis_host_view", [p, ctypes.POINTER(View)], None),
    ):
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = args, result
    if lib.beavis_view_size() != ctypes.sizeof(View):
        raise AppLibraryError(f"{path} reports a view of {lib.beavis_view_size()} bytes, this code reads "
                              f"{ctypes.sizeof(View)}: rebuild it (`make app`)")
    return lib


class AppCore:
    """One vehicle's app. Not thread-safe: the firmware calls it under its lock."""

    def __init__(self, camera: I2cDevice | None = None) -> None:
        self.lib = _library(library_path())
        words = (self.lib.beavis_host_size() + 7) // 8
        self._host = (ctypes.c_uint64 * words)()  # (8-byte aligned, freed with this object)
        self.camera = camera
        # The callbacks live as long as the app: C holds their addresses.
        self._read, self._write = _READ(self._i2c_read), _WRITE(self._i2c_write)
        self.lib.beavis_host_init(self._host, camera is not None, self._read, self._write)
        self._packet = ctypes.create_string_buffer(MTU)
        self._console = ctypes.create_string_buffer(CONSOLE_BYTES)
        self.view = View()
        self._refresh()

    def _refresh(self) -> None:
        self.lib.beavis_host_view(self._host, ctypes.byref(self.view))

    def receive(self, data: bytes, now_ms: int) -> None:
        """One app-channel packet from the station (a malformed one is counted in `view.malformed`)."""
        self.lib.beavis_host_receive(self._host, data, len(data), now_ms & 0xFFFFFFFF)
        self._refresh()

    def tick(self, now_ms: int, pm_state: int) -> None:
        """The app's 10 ms tick: watchdog, battery, motors, the next thermal chunks."""
        self.lib.beavis_host_tick(self._host, now_ms & 0xFFFFFFFF, pm_state)
        self._refresh()

    def camera_step(self, now_ms: int) -> None:
        """The camera driver's turn: it reads the MLX90640 if a subpage is ready."""
        self.lib.beavis_host_camera(self._host, now_ms & 0xFFFFFFFF)
        self._refresh()

    def set_watchdog_ms(self, ms: int) -> None:
        if ms != self.view.watchdog_ms:
            self.lib.beavis_host_set_watchdog_ms(self._host, ms)
            self._refresh()

    def set_thermal_every(self, every: int) -> None:
        if every != self.view.thermal_every:
            self.lib.beavis_host_set_thermal_every(self._host, every)
            self._refresh()

    def packets(self) -> list[bytes]:
        """Everything the app queued for the radio, oldest first."""
        out = []
        while n := self.lib.beavis_host_next(self._host, self._packet):
            out.append(self._packet.raw[:n])
        return out

    def console(self) -> bytes:
        """What the app printed since the last call."""
        n = self.lib.beavis_host_console(self._host, self._console, CONSOLE_BYTES)
        return self._console.raw[:n]

    def camera_celsius(self) -> np.ndarray:
        """The camera driver's latest temperatures (24 x 32, deg C): both subpages as last computed."""
        out = np.zeros((24, 32), dtype=np.float32)
        self.lib.beavis_host_celsius(self._host, out.ctypes.data)
        return out

    def encode_frame(self, celsius: np.ndarray) -> bytes:
        """A frame's wire bytes as the app makes them (b"" for a frame it refuses to send)."""
        frame = np.ascontiguousarray(celsius, dtype=np.float32)
        if frame.size != THERMAL_PIXELS:
            raise ValueError(f"a thermal frame has {THERMAL_PIXELS} pixels, got {frame.size}")
        raw = ctypes.create_string_buffer(THERMAL_PIXELS + 4)
        n = self.lib.beavis_host_encode(frame.ctypes.data, raw)
        return raw.raw[:n]

    # --- the camera's bus: C calls these -------------------------------------------------------
    def _i2c_read(self, _ctx: int | None, reg: int, words: ctypes._Pointer[ctypes.c_uint16], n: int) -> int:
        # An exception cannot cross into C: it is the bus error the driver handles (-1).
        try:
            assert self.camera is not None
            data = np.ascontiguousarray(self.camera.read(reg, n), dtype=np.uint16)
            if data.shape != (n,):
                raise OSError(f"the device answered {data.size} words of {n}")
            ctypes.memmove(words, data.ctypes.data, 2 * n)
            return 0
        except OSError:
            return -1
        except Exception:  # a bug in the emulated device: said, and an I2C error to the app
            log.exception("the emulated I2C device failed a read of 0x%04x", reg)
            return -1

    def _i2c_write(self, _ctx: int | None, reg: int, word: int) -> int:
        try:
            assert self.camera is not None
            self.camera.write(reg, word)
            return 0
        except OSError:
            return -1
        except Exception:
            log.exception("the emulated I2C device failed a write of 0x%04x", reg)
            return -1
