"""Where a campaign's flights run: on this machine's cores (`local`, a process pool) or on Ray
(`ray`, whatever cluster `ray.init()` resolves: `RAY_ADDRESS`, `ray job submit`, or a local
instance). A campaign hands the engine a list of tasks, each a chunk of flights whose batch and
seeds depend on the campaign's `n` and `seed` only, never on how many workers fly them: the same
seed gives the same JSON on one worker, two, or a cluster. Results come back in task order,
gathered as they finish behind a progress bar with the campaign's running summary.

A worker that dies (killed, out of memory) costs only the chunks it was flying: those are flown
again once, the chunks already done are kept, not flown again; a chunk lost twice ends the
campaign with an `EngineError` naming it. An error raised by a task itself is the campaign's and
is raised as it is.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import socket
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np

from groundstation.programs.children import dies_with_parent

ENGINES = ("local", "ray")
R = TypeVar("R")


class EngineError(RuntimeError):
    """The campaign could not be flown where it was asked to be (no Ray, a Ray that does not
    answer, a chunk whose worker died twice): the message names it."""


@dataclass(frozen=True)
class Task(Generic[R]):
    """One chunk of a campaign: `fn(*args)` in a worker (`fn` at module level, so it pickles);
    `flights` is what the progress bar counts and `name` what an error calls it."""

    fn: Callable[..., R]
    args: tuple[Any, ...]
    flights: int
    name: str


def chunk_seed(seed: int, chunk: int) -> int:
    """The seed of a campaign's chunk `chunk`: the campaign's own for the first (so a campaign of
    one chunk flies exactly what it flew before chunks existed), an independent stream of numpy's
    SeedSequence for the others."""
    return seed if chunk == 0 else int(np.random.SeedSequence([seed, chunk]).generate_state(1)[0])


def chunks(n: int, size: int) -> list[tuple[int, int]]:
    """(chunk index, trials in it) covering `n` trials in chunks of at most `size`."""
    return [(j, min(size, n - j * size)) for j in range((n + size - 1) // size)]


def cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


Summary = Callable[[dict[int, Any]], str]


@dataclass
class Engine:
    """Runs a campaign's tasks: `kind` local or ray; `workers` the local pool's size (None: every
    core here); `quiet` no progress bar (stderr stays free)."""

    kind: str = "local"
    workers: int | None = None
    quiet: bool = True
    label: str = "campaign"
    retried: list[str] = field(default_factory=list)  # the chunks flown again after a worker died

    def __post_init__(self) -> None:
        if self.kind not in ENGINES:
            raise EngineError(f"--engine takes {' or '.join(ENGINES)}, got {self.kind!r}")
        if self.workers is not None and self.workers < 1:
            raise EngineError(f"--workers must be at least 1, got {self.workers}")

    def map(self, tasks: Sequence[Task[R]], summary: Summary | None = None) -> list[R]:
        """Every task's result, in task order."""
        bar = ProgressBar(self.label, sum(t.flights for t in tasks), self.quiet)
        done: dict[int, Any] = {}

        def finished(i: int, result: Any) -> None:
            done[i] = result
            bar.advance(tasks[i].flights, summary(done) if summary is not None else "")

        try:
            if self.kind == "ray":
                # (Ray's driver prints what its raylet says, a worker's death among it, on stdout:
                # a campaign's stdout is its JSON)
                with contextlib.redirect_stdout(sys.stderr):
                    _on_ray(tasks, finished, self.retried)
            elif (self.workers or cores()) == 1 or len(tasks) == 1:
                for i, t in enumerate(tasks):
                    finished(i, t.fn(*t.args))
            else:
                _on_pool(tasks, min(self.workers or cores(), len(tasks)), finished, self.retried)
        finally:
            bar.close()
        return [done[i] for i in range(len(tasks))]


def _on_pool(tasks: Sequence[Task[Any]], workers: int, finished: Callable[[int, Any], None],
             retried: list[str]) -> None:
    """The tasks on a pool of `workers` processes (spawned: numba and threads do not survive a
    fork). A dead worker breaks the whole pool (every chunk in flight fails with it), so a new pool
    takes the chunks left, each at most once more."""
    left, attempts = list(range(len(tasks))), dict.fromkeys(range(len(tasks)), 0)
    while left:
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker,
                                   initargs=(os.getpid(),))
        broken: list[int] = []
        try:
            running: dict[Future[Any], int] = {pool.submit(tasks[i].fn, *tasks[i].args): i for i in left}
            while running:
                ready, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in ready:
                    i = running.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        broken.append(i)
                        continue
                    finished(i, result)
        finally:  # (a task's own error: the chunks still queued are not flown for nothing)
            pool.shutdown(wait=True, cancel_futures=True)
        for i in broken:
            attempts[i] += 1
            if attempts[i] > 1:
                raise EngineError(f"{tasks[i].name}: its worker died twice; the campaign stopped "
                                  f"({len(tasks) - len(broken)} of {len(tasks)} chunks had finished)")
        retried.extend(tasks[i].name for i in broken)
        left = sorted(broken)


def ray_runtime() -> Any:  # (Any: the ray module, optional and untyped)
    """Ray, started or joined as `ray.init()` resolves it. A local instance started here listens
    on loopback only (Ray's single-machine mode), a cluster is whatever RAY_ADDRESS names."""
    if not os.environ.get("RAY_ADDRESS"):
        # Ray's own switch for a one-machine instance: its node address is the loopback, so its
        # servers answer nobody else (by default they bind every interface).
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise EngineError("--engine ray needs Ray: pip install 'beavis-gs[ray]'") from None
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        _answers(address)
        try:
            ray.init(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
        except (ConnectionError, TimeoutError, RuntimeError) as exc:
            raise EngineError(f"Ray at {address or 'a new local instance'} did not answer: {exc}") from None
    return ray


def _answers(address: str | None, timeout_s: float = 5.0) -> None:
    """EngineError unless a Ray address of the form host:port (or ray://host:port) takes a TCP
    connection. Ray itself keeps retrying an address that does not answer for minutes, silently;
    "auto", "local" and no address are Ray's to resolve."""
    if not address or "://" not in address and ":" not in address:
        return
    host, _, port = address.split("://", 1)[-1].rpartition(":")
    if not port.isdigit():
        raise EngineError(f"RAY_ADDRESS {address!r} is not host:port")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise EngineError(f"Ray at {address} did not answer within {timeout_s:g} s "
                          f"({exc.strerror or type(exc).__name__}): is the cluster up? nothing was flown") from None


def _on_ray(tasks: Sequence[Task[Any]], finished: Callable[[int, Any], None], retried: list[str]) -> None:
    """The tasks as Ray tasks (Ray retries one whose worker died, once), gathered as they finish."""
    ray = ray_runtime()
    remote = ray.remote(max_retries=1)(_call)
    running = {remote.remote(t.fn, t.args): i for i, t in enumerate(tasks)}
    while running:
        ready, _ = ray.wait(list(running), num_returns=1)
        i = running.pop(ready[0])
        try:
            finished(i, ray.get(ready[0]))
        except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError) as exc:
            raise EngineError(f"{tasks[i].name}: its Ray worker died twice; the campaign stopped "
                              f"({len(tasks) - len(running) - 1} of {len(tasks)} chunks had finished; "
                              f"{type(exc).__name__})") from None
        except ray.exceptions.RayTaskError as exc:
            raise exc.as_instanceof_cause() from None


def _call(fn: Callable[..., Any], args: tuple[Any, ...]) -> Any:
    _one_thread()
    return fn(*args)


def _worker(campaign: int) -> None:
    """A local pool's worker, before its first task (`campaign`: the pid that started it)."""
    dies_with_parent(campaign)
    _one_thread()


def _one_thread() -> None:
    """OpenCV's own threads off in a worker: the workers already take every core, and the person
    detector's threads of two workers on two cores made each frame three times slower (104 ms
    against 34 ms alone), the pair slower than one worker."""
    import cv2

    cv2.setNumThreads(1)


class ProgressBar:
    """The flights done, on stderr through tqdm, with the campaign's running summary beside it."""

    def __init__(self, label: str, total: int, quiet: bool, unit: str = "flight") -> None:
        self._bar: Any = None
        if not quiet:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=label, unit=unit, file=sys.stderr, leave=False)

    def advance(self, flights: int, summary: str) -> None:
        if self._bar is not None:
            if summary:
                self._bar.set_postfix_str(summary, refresh=False)
            self._bar.update(flights)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
