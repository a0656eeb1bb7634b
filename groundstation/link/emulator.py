"""The emulated vehicle as a child process: `beavis-gs sitl` on a free loopback port, driven over
its stdin with typed control commands (impairments and the emulated world, protocols/emulator.py)
and stopped when its stdin closes, so it never outlives the station that started it."""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
from typing import IO

from protocols import emulator as ctl
from protocols.errors import ProtocolError


def _ordinary_priority() -> None:
    """The emulated vehicle stands for other hardware: it must not inherit the flight process's
    real-time priority and compete with the loop it serves."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.setpriority(os.PRIO_PROCESS, 0, 0)
    except (AttributeError, PermissionError, OSError):
        pass


class EmulatorError(RuntimeError):
    """The emulator could not be started or did not answer."""


class Emulator:
    def __init__(self, seed: int = 0, battery_pct: float = 100.0, thermal: bool = True,
                 start_timeout_s: float = 20.0) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "firmware_bridge", "--udp-port", "0", "--stdin-control",
             "--seed", str(seed), "--battery-pct", str(battery_pct), "--thermal", "on" if thermal else "off"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1, preexec_fn=_ordinary_priority)
        self._lines: queue.Queue[str] = queue.Queue()
        self._lock = threading.Lock()
        threading.Thread(target=self._read, name="emulator-stdout", daemon=True).start()
        try:
            self.uri = self._line(start_timeout_s)
        except EmulatorError:
            self.stop()
            raise
        if not self.uri.startswith("udp://"):
            self.stop()
            raise EmulatorError(f"emulator printed {self.uri!r}, not its URI")

    @property
    def _stdin(self) -> IO[str]:
        assert self.proc.stdin is not None  # (opened with stdin=PIPE)
        return self.proc.stdin

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.put(line.strip())

    def _line(self, timeout_s: float) -> str:
        try:
            return self._lines.get(timeout=timeout_s)
        except queue.Empty:
            raise EmulatorError(f"the emulator said nothing for {timeout_s} s (exit code {self.proc.poll()})") from None

    def send(self, command: ctl.SimCommand) -> None:
        if self.proc.poll() is not None:
            raise EmulatorError(f"the emulator has exited ({self.proc.returncode})")
        with self._lock:
            self._write(command)

    def _write(self, command: ctl.SimCommand) -> None:
        try:
            self._stdin.write(ctl.encode(command) + "\n")
            self._stdin.flush()
        except (OSError, ValueError) as exc:
            raise EmulatorError(f"the emulator does not listen: {exc}") from None

    def truth(self) -> ctl.SimTruth:
        """The simulated vehicle's true position, motor PWM and arming (for tests and the emulator's panel)."""
        with self._lock:
            while not self._lines.empty():
                self._lines.get_nowait()
            self._write(ctl.TruthRequest())
            while True:
                line = self._line(5.0)
                if line.startswith(ctl.SimTruth.WORD + " "):
                    try:
                        return ctl.SimTruth.decode(line)
                    except ProtocolError as exc:
                        raise EmulatorError(f"the emulator answered garbage: {exc}") from None

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self._stdin.close()
                self.proc.wait(timeout=5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        for stream in (self.proc.stdin, self.proc.stdout):
            try:
                if stream is not None:
                    stream.close()
            except OSError:
                pass
