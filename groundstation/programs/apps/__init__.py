"""The programs the station runs as: `serve` (the service, and a log's replay), `fly` (one mission,
headless), `demo` (a lockstep flight in the terminal), `campaign` (one of the paper's evaluations)
and `logs` (the recorded flights)."""
