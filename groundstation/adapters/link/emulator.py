"""The emulated vehicle, as a station reaches it: `beavis-gs sitl` on a free loopback port, driven
with typed control commands (impairments and the emulated world, protocols/control_lines.py) over its
control socket.

It is started detached (a session of its own, no pipe to us), so that like a real vehicle it
outlives a crash of any station process; `run_dir/vehicle.json` says where it is, and the next
flight process (restarted by the API process, or of a new `serve`) finds it there, in the air if
it was. A station that stops normally powers it off (`quit`); one nobody comes back to powers
itself off after IDLE_EXIT_S with nothing heard."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from protocols import control_lines as ctl
from protocols.errors import ProtocolError
from protocols.scheduling import ordinary

VEHICLE_FILE = "vehicle.json"
IDLE_EXIT_S = 120.0  # an emulator nobody talks to (its station crashed and never came back) powers off


def _alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie, one exited that nobody reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True  # (no /proc: it answered the signal)


def _lines(proc: subprocess.Popen[str], n: int, timeout_s: float) -> list[str]:
    """The first n lines the process prints, as many as came within timeout_s."""
    got: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for _ in range(n):
            got.append(proc.stdout.readline().strip())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout_s)
    return list(got)


class EmulatorError(RuntimeError):
    """The emulator could not be started or did not answer."""


class Emulator:
    def __init__(self, run_dir: Path, seed: int = 0, battery_pct: float = 100.0, thermal: str = "on",
                 world: str | None = None, camera: bool = False, start_timeout_s: float = 20.0,
                 home_m: tuple[float, float] = (0.0, 0.0), radio_share: float | None = None,
                 thermal_every: int = 1) -> None:
        """The emulated vehicle a station before us left running in `run_dir` (`adopted`), or a new
        one (`radio_share`: its share of a radio it shares with others; None, one of its own;
        `thermal_every`: its beavis.thermEvery at power-on, as a vehicle flown on it before kept it)."""
        self.run_dir = run_dir
        run_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
        self.control = run_dir / "vehicle.sock"
        self._lock = threading.Lock()
        self._conn: socket.socket | None = None
        self.proc: subprocess.Popen[str] | None = None
        self.pid = 0
        self.camera_uri: str | None = None  # the emulated AI-deck's stream, when it carries one
        found = self._find()
        self.adopted = found is not None
        if found is not None:
            self.uri, self.pid, self.camera_uri = found
        else:
            extra = ([] if world is None else ["--world", world]) + (["--camera-port", "0"] if camera else []) + (
                [] if radio_share is None else ["--radio-share", repr(radio_share)]) + (
                ["--thermal-every", str(thermal_every)])
            self.uri, self.pid, self.camera_uri = self._spawn([
                "--seed", str(seed), "--battery-pct", str(battery_pct), "--thermal", thermal,
                "--home", f"{home_m[0]!r},{home_m[1]!r}", *extra], start_timeout_s, camera)

    def _find(self) -> tuple[str, int, str | None] | None:
        """The vehicle `vehicle.json` names, if it is still there and answers."""
        try:
            d = json.loads((self.run_dir / VEHICLE_FILE).read_text())
            uri, pid, camera = str(d["uri"]), int(d["pid"]), d.get("camera")
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if not _alive(pid):
            return None
        try:
            self.truth()
        except EmulatorError:
            return None
        return uri, pid, None if camera is None else str(camera)

    def _spawn(self, vehicle_args: list[str], timeout_s: float, camera: bool) -> tuple[str, int, str | None]:
        proc = self.proc = subprocess.Popen(
            [sys.executable, "-m", "firmware_bridge", "--udp-port", "0", "--control", str(self.control),
             "--idle-exit-s", str(IDLE_EXIT_S), *vehicle_args],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True, start_new_session=True,
            preexec_fn=ordinary)  # (it raises itself to the vehicle's own priority)
        assert proc.stdout is not None
        printed = _lines(proc, 2 if camera else 1, timeout_s) + ["", ""]
        uri, camera_uri = printed[0], printed[1] if camera else None
        proc.stdout.close()  # (it prints nothing more: its replies go to the control socket)
        if not uri.startswith("udp://") or (camera and not str(camera_uri).startswith("tcp://")):
            self.stop()
            raise EmulatorError(f"the emulator printed {uri!r} {camera_uri or ''} within {timeout_s} s, not its "
                                f"URIs (exit code {proc.poll()})")
        tmp = self.run_dir / (VEHICLE_FILE + ".new")
        tmp.write_text(json.dumps({"uri": uri, "pid": proc.pid, "control": str(self.control), "camera": camera_uri}))
        tmp.replace(self.run_dir / VEHICLE_FILE)
        return uri, proc.pid, camera_uri


    def _connected(self) -> socket.socket:
        if self._conn is None:
            conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            conn.settimeout(5.0)
            try:
                conn.connect(str(self.control))
            except OSError as exc:
                conn.close()
                raise EmulatorError(f"the emulator does not answer at {self.control}: {exc}") from None
            self._conn = conn
        return self._conn

    def _write(self, command: ctl.SimCommand) -> socket.socket:
        for attempt in range(2):  # (a connection the emulator dropped is opened again once)
            conn = self._connected()
            try:
                conn.sendall((ctl.encode(command) + "\n").encode())
                return conn
            except OSError as exc:
                self._drop()
                if attempt:
                    raise EmulatorError(f"the emulator does not listen: {exc}") from None
        raise AssertionError("unreachable")

    def _drop(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def send(self, command: ctl.SimCommand) -> None:
        with self._lock:
            self._write(command)

    def truth(self) -> ctl.SimTruth:
        """The simulated vehicle's true position, motor PWM and arming (for tests and the emulator's panel)."""
        with self._lock:
            conn = self._write(ctl.TruthRequest())
            buf = b""
            try:
                while b"\n" not in buf:
                    got = conn.recv(4096)
                    if not got:
                        raise OSError("closed")
                    buf += got
            except OSError as exc:
                self._drop()
                raise EmulatorError(f"the emulator did not answer: {exc}") from None
            line = buf.split(b"\n", 1)[0].decode(errors="replace")
            try:
                return ctl.SimTruth.decode(line)
            except ProtocolError as exc:
                raise EmulatorError(f"the emulator answered garbage: {exc}") from None

    def detach(self) -> None:
        """Leave the vehicle running (a station handing it on): only our connection closes."""
        with self._lock:
            self._drop()

    def stop(self) -> None:
        """Power the vehicle off and wait until it is gone."""
        with self._lock:
            with contextlib.suppress(EmulatorError, OSError):
                self._write(ctl.Quit())
            self._drop()
        if self.proc is not None:  # ours: reaped
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        elif self.pid and _alive(self.pid):  # adopted: not our child
            deadline = time.monotonic() + 5.0
            while _alive(self.pid) and time.monotonic() < deadline:
                time.sleep(0.05)
            if _alive(self.pid):
                os.kill(self.pid, signal.SIGKILL)
        with contextlib.suppress(OSError):
            (self.run_dir / VEHICLE_FILE).unlink()
