"""How a campaign is cut into tasks (groundstation/programs/lockstep/engine.py): the chunks and
their seeds depend on the campaign's n and seed only, so any number of workers flies the same
flights; in-process only (the pool and Ray are tests/service/test_engine.py's)."""

from __future__ import annotations

import pytest

from groundstation.programs.lockstep.campaigns import faults
from groundstation.programs.lockstep.engine import Engine, EngineError, Task, chunk_seed, chunks


def test_a_campaign_of_one_chunk_keeps_its_own_seed_and_the_others_get_streams_of_their_own() -> None:
    assert chunk_seed(7, 0) == 7
    seeds = {chunk_seed(7, j) for j in range(1, 200)} | {chunk_seed(8, j) for j in range(1, 200)}
    assert len(seeds) == 398 and not seeds & {7, 8, 9, 10}  # (no chunk repeats another's or a neighbour seed's)


def test_chunks_cover_the_trials_once() -> None:
    assert chunks(12_000, 5000) == [(0, 5000), (1, 5000), (2, 2000)]
    assert chunks(1, 5000) == [(0, 1)]
    assert sum(c for _, c in chunks(100_000, faults.CHUNK_TRIALS)) == 100_000


def test_the_faults_campaign_is_the_same_tasks_whoever_flies_it() -> None:
    tasks = faults._tasks(12_000, 5, 1.0)
    assert [t.args[:4] for t in tasks[::3]] == [(5000, 5, 1.0, "beavis"), (5000, chunk_seed(5, 1), 1.0, "beavis"),
                                                (2000, chunk_seed(5, 2), 1.0, "beavis")]
    assert [t.args[3] for t in tasks[:2]] == ["beavis", "paper"] and tasks[2].args == (5000, 5, 1.0, None)
    assert sum(t.flights for t in tasks) == 5 * 12_000  # 2n flights per detector, n for the reference


def test_one_worker_flies_the_tasks_here_in_order() -> None:
    tasks = [Task(pow, (2, k), 1, f"task {k}") for k in range(5)]
    assert Engine(workers=1).map(tasks) == [1, 2, 4, 8, 16]


@pytest.mark.parametrize("kind, workers, message", [("slurm", None, "--engine takes local or ray"),
                                                    ("local", 0, "--workers must be at least 1")])
def test_an_engine_it_cannot_be_is_refused(kind: str, workers: int | None, message: str) -> None:
    with pytest.raises(EngineError, match=message):
        Engine(kind, workers)
