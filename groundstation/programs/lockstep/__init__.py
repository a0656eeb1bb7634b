"""Lockstep batch simulation: the plant and the flight core together, no sockets (campaigns, bench)."""
