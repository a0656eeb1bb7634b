"""The programs the station runs as: `serve` (the service), `fly` (one mission, headless) and `demo`
(a lockstep flight in the terminal)."""
