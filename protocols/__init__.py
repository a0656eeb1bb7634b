"""The shared vocabulary of vehicle and ground station: telemetry samples, and later CRTP and the
BEAVIS app-channel messages. Pure code: imports nothing of ours, does no I/O (`scheduling` asks the OS for a
scheduling class, no more)."""
