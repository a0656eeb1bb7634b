"""The emulated vehicle's control lines over a Unix socket (mode 0600: its owner only), for a
station that must be able to reach its vehicle again after a crash of its own: stdin dies with
the process that held it, a socket path does not. Any number of clients, one after another or
at once; each gets its replies (the `truth` line) on its own connection. Not a network port:
nothing listens on an address."""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path

Handle = Callable[[str, Callable[[str], None]], None]  # (a line, where its reply goes)


class ControlSocket:
    def __init__(self, path: Path, handle: Handle) -> None:
        self.path = path
        self._handle = handle
        if path.is_socket():  # a vehicle that died left it: nobody answers there
            path.unlink()
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        old = os.umask(0o177)  # created 0600, never readable by others for an instant
        try:
            self.sock.bind(str(path))
        finally:
            os.umask(old)
        self.sock.listen(4)
        self.clients = 0
        self.last_seen = time.monotonic()
        self._lock = threading.Lock()

    def start(self) -> ControlSocket:
        threading.Thread(target=self._accept, name="control-accept", daemon=True).start()
        return self

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self._serve, args=(conn,), name="control-client", daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        with self._lock:
            self.clients += 1
        try:
            with conn, conn.makefile("r", encoding="utf-8", errors="replace") as lines:

                def reply(text: str) -> None:
                    with contextlib.suppress(OSError):
                        conn.sendall((text + "\n").encode())

                for line in lines:
                    self.last_seen = time.monotonic()
                    self._handle(line, reply)
        except OSError:
            pass
        finally:
            with self._lock:
                self.clients -= 1
                self.last_seen = time.monotonic()

    def stop(self) -> None:
        self.sock.close()
        with contextlib.suppress(OSError):
            self.path.unlink()
