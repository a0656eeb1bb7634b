"""Flight logs: the recorder (every topic into MCAP, a file per flight), the log file it writes,
and the checks and recovery of what it wrote."""

from groundstation.adapters.recorder.recorder import Recorder

__all__ = ["Recorder"]
