"""The station's log lines on the bus: Python's logging records (cflib's warnings and errors, and
ours from INFO up) published as `LogLine`, so the recorder keeps them with the flight and Foxglove
shows them in its Log panel. Installed once in each process, the flight's and the API's."""

from __future__ import annotations

import logging
import threading
import time

from groundstation.core.bus import Bus
from protocols.messages import LogLine

OURS = "groundstation"  # our loggers' prefix: recorded from INFO; everyone else's from WARNING


class BusLogHandler(logging.Handler):
    def __init__(self, bus: Bus, process: str) -> None:
        super().__init__(level=logging.INFO)
        self.bus, self.process = bus, process
        self._inside = threading.local()  # a subscriber that logs while handling a line starts no loop

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING or record.name.split(".")[0] == OURS

    def emit(self, record: logging.LogRecord) -> None:
        if getattr(self._inside, "busy", False):
            return
        self._inside.busy = True
        try:
            self.bus.publish(LogLine(t_ns=time.monotonic_ns(), level=record.levelname, name=record.name,
                                     message=record.getMessage(), process=self.process))
        except Exception:  # noqa: BLE001 - logging must never break what logged
            self.handleError(record)
        finally:
            self._inside.busy = False


def install(bus: Bus, process: str) -> BusLogHandler:
    """The handler on the root logger; our loggers lowered to INFO. Where nothing handled logging
    yet, warnings still reach stderr as Python's last resort printed them."""
    root = logging.getLogger()
    if not root.handlers:
        root.addHandler(_stderr())
    handler = BusLogHandler(bus, process)
    root.addHandler(handler)
    ours = logging.getLogger(OURS)
    if ours.level == logging.NOTSET:
        ours.setLevel(logging.INFO)
    return handler


def _stderr() -> logging.Handler:
    h = logging.StreamHandler()
    h.setLevel(logging.WARNING)
    return h


def uninstall(handler: BusLogHandler) -> None:
    logging.getLogger().removeHandler(handler)
