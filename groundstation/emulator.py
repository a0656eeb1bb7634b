"""The emulated vehicle as a child process: `beavis-gs sitl` on a free loopback port, driven over
its stdin (impairments and the emulated world) and stopped when its stdin closes, so it never
outlives the station that started it."""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading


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
    def __init__(self, seed: int = 0, battery_pct: float = 100.0, start_timeout_s: float = 20.0) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "groundstation.cli", "sitl", "--udp-port", "0", "--stdin-control",
             "--seed", str(seed), "--battery-pct", str(battery_pct)],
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

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._lines.put(line.strip())

    def _line(self, timeout_s: float) -> str:
        try:
            return self._lines.get(timeout=timeout_s)
        except queue.Empty:
            raise EmulatorError(f"the emulator said nothing for {timeout_s} s (exit code {self.proc.poll()})") from None

    def send(self, command: str) -> None:
        if self.proc.poll() is not None:
            raise EmulatorError(f"the emulator has exited ({self.proc.returncode})")
        with self._lock:
            self.proc.stdin.write(command + "\n")
            self.proc.stdin.flush()

    def truth(self) -> dict:
        """The simulated vehicle's true position, motor PWM and arming (for tests and the emulator's panel)."""
        with self._lock:
            while not self._lines.empty():
                self._lines.get_nowait()
            self.proc.stdin.write("truth\n")
            self.proc.stdin.flush()
            while True:
                line = self._line(5.0)
                if line.startswith("truth "):
                    w = line.split()[1:]
                    return {"position_m": [float(v) for v in w[:3]], "pwm": [int(v) for v in w[3:7]], "armed": w[7] == "1"}

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        for stream in (self.proc.stdin, self.proc.stdout):
            try:
                stream.close()
            except OSError:
                pass
