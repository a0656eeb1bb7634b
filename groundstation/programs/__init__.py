"""The programs: the lockstep campaigns, the command-line apps, the benchmarks, and the CLI that
dispatches to them."""
