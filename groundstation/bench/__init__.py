"""The benchmarks behind `beavis-gs bench`: each measures against a baseline in the same run and
reports ratios (docs/BENCHMARKS.md records every figure with its command)."""
