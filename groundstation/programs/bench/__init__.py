"""The benchmarks behind `beavis-gs bench`: each measures against a baseline in the same run and
reports ratios (docs/BENCHMARKS.md records every figure with its command)."""

from __future__ import annotations

from protocols.json_types import JsonObject


def run_bench(what: str, seconds: float | None = None, browsers: int = 3, foxglove: bool = False,
              fuzz: bool = False, survey: bool = False, camera: bool = False, vehicles: int = 1) -> JsonObject:
    """`beavis-gs bench WHAT`: the benchmark's result. `seconds`, the measuring time per
    configuration, is each benchmark's own by default; link, loop and ui keep a floor of theirs."""
    if what == "link":
        from groundstation.programs.bench.link import bench_link

        return bench_link(seconds=max(seconds or 10.0, 5.0))
    if what == "loop" and vehicles > 1:
        from groundstation.programs.bench.loop import bench_fleet

        return bench_fleet(seconds=max(seconds or 60.0, 10.0), vehicles=vehicles)
    if what == "loop":
        from groundstation.programs.bench.loop import bench_loop

        return bench_loop(seconds=max(seconds or 60.0, 10.0), foxglove=foxglove, garbage=fuzz, survey=survey,
                          camera=camera)
    if what == "recorder":
        from groundstation.programs.bench.recorder import bench_recorder

        return bench_recorder()
    if what == "world":
        from groundstation.programs.bench.world import bench_world

        return bench_world(seconds=seconds or 5.0)
    if what == "ui":
        from groundstation.programs.bench.ui import bench_ui

        return bench_ui(browsers=max(browsers, 1), seconds=max(seconds or 20.0, 5.0), vehicles=vehicles)
    from groundstation.programs.bench.sim import bench_sim

    return bench_sim(min_s=seconds or 3.0)
