"""`beavis-gs tune`: Ray Tune with Optuna's search over our fault detector's thresholds and the
recovery controller's gains. Each trial flies a batch of fault flights (`faults.fault_flights`,
half with a motor cut) on the training seed at the tuning wind; the objective is the share
recovered with no false alarm and a margin to one, detection p90 the tie-break. The search's best
sets and the built-in one are flown again on a validation seed and the best there is chosen; it is
then flown on a seed neither saw, beside the built-in set, and written as a parameter file
(`--params FILE`) whose provenance carries both held-out figures and the search's curve.

Ray is started (or joined) once for the whole run, as `--engine ray` does (engine.py), and its
trial actors are reused: the overhead it adds, start-up included, is measured and reported.
Every trial flies the same seed, so sets are compared on the same gusts and the same cuts; with
trials running side by side the search's order, and so its result, may differ from run to run.
"""

from __future__ import annotations

import contextlib
import math
import sys
import tempfile
import time
from typing import Any

from groundstation.core.flight.params import TUNABLE, FlightParams
from groundstation.programs.lockstep.campaigns.faults import CHUNK_TRIALS, detector_figures, fault_flights, joined
from groundstation.programs.lockstep.engine import (
    Engine,
    EngineError,
    ProgressBar,
    Task,
    chunk_seed,
    chunks,
    cores,
    ray_runtime,
)
from protocols.json_types import JsonObject

# What the search moves, each within its tunable range (params.TUNABLE), on a log scale where
# the value spans a factor of several. The spin limit stays above the spin rate by construction.
SPACE: dict[str, tuple[float, float, bool]] = {
    "fault_monitor.threshold": (55.0, 150.0, True),  # (below 55 a 100-flight trial may show no false alarm
    # that a thousand flights would: 60 is the built-in, free of them in 1000 gusty flights)
    "fault_monitor.evidence_scale": (0.02, 0.12, True),
    "fault_monitor.min_loss": (0.3, 0.7, False),
    "controller.recover_speed": (0.3, 1.4, False),
    "controller.recover_speed_gain": (0.15, 0.6, False),
    "controller.recover_sink_floor": (0.05, 0.3, False),
    "controller.recover_min_time_s": (0.4, 3.0, True),
    "controller.recover_kv": (0.3, 1.2, False),
    "controller.recover_sink_limit": (0.2, 0.5, False),
    "controller.recover_window_rad": (0.7, 1.3, False),
    "controller.recover_push_gain": (1.5, 4.0, False),
    "controller.recover_spin_rate": (1.2, 2.8, False),
    "controller.recover_spin_gain": (0.2, 0.8, False),
}
RESULT_KEYS = ("score", "recovered_fraction", "false_alarms", "alarm_margin_p99", "detect_p90_s")
SEED_GAP = 3  # a campaign of seed s draws from s, s + 1 and s + 2: training and held-out seeds this far apart


# The flights without a fault keep their distance from an alarm: the 99th percentile of their peak
# statistic over its threshold stays under this (the built-in's: 0.33 in 500 flights at wind 2.5,
# where the largest peak varies from 0.43 to 0.78 from seed to seed: too noisy to judge a set by).
ALARM_MARGIN = 0.5
FINALISTS = 4  # the best sets of the search, flown again on a validation seed before one is chosen


def score(fig: JsonObject) -> float:
    """Recovered share; a set with a false alarm, or one whose flights without a fault come nearer
    an alarm than ALARM_MARGIN, loses to every set that does not (a 100-flight trial may show
    no alarm where a thousand flights would); a quicker detection wins a tie (a second of p90
    weighs a tenth of one flight in a thousand)."""
    recovered = fig["recovered_fraction"] or 0.0
    margin = fig["alarm_margin_p99"] or 0.0
    if fig["false_alarms"] or margin > ALARM_MARGIN:
        return recovered - 1.0 - margin
    return recovered - 1e-4 * (fig["detect_p90_s"] or 10.0)


def _key(name: str) -> str:
    return name.replace(".", "__")  # (Ray Tune reads dots and slashes in a key as nesting)


def fly_set(values: dict[str, float], n: int, seed: int, wind_mps: float) -> dict[str, float]:
    """`n` fault trials (2n flights) flown on these values ("section.key"); the figures a trial keeps."""
    t0 = time.perf_counter()
    fig = detector_figures(fault_flights(n, seed, wind_mps, "beavis", True, FlightParams().with_values(values)))
    return {"score": score(fig), "recovered_fraction": fig["recovered_fraction"] or 0.0,
            "false_alarms": fig["false_alarms"], "alarm_margin_p99": fig["alarm_margin_p99"] or 0.0,
            "detect_p90_s": fig["detect_p90_s"] or math.nan, "trial_s": time.perf_counter() - t0}


def fly_trial(config: dict[str, float], n: int, seed: int, wind_mps: float) -> dict[str, float]:
    """One Ray Tune trial: the set in `config` flown (`fly_set`)."""
    return fly_set({name: config[_key(name)] for name in SPACE}, n, seed, wind_mps)


def held_out(n: int, seed: int, wind_mps: float, engine: Engine, params: FlightParams | None) -> JsonObject:
    """Our detector's figures on `n` fault trials of `seed` (in the campaign's chunks)."""
    tasks = [Task(fault_flights, (c, chunk_seed(seed, j), wind_mps, "beavis", True, params), 2 * c, f"chunk {j}")
             for j, c in chunks(n, CHUNK_TRIALS)]
    return detector_figures(joined(engine.map(tasks)))


def _search(trials: int, n: int, seed: int, wind_mps: float, quiet: bool, storage: str) -> list[dict[str, Any]]:
    """The Ray Tune run: every trial's values and figures, in the order they finished."""
    ray = ray_runtime()
    from ray import tune
    from ray.tune.search import ConcurrencyLimiter
    from ray.tune.search.optuna import OptunaSearch

    bar = ProgressBar("tune", trials, quiet, unit="trial")
    done: list[dict[str, Any]] = []

    class Progress(tune.Callback):
        def on_trial_complete(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
            result = trial.last_result or {}
            if "score" in result:
                done.append({"values": {name: trial.config[_key(name)] for name in SPACE},
                             **{k: result[k] for k in RESULT_KEYS}, "trial_s": result["trial_s"]})
                best = max(d["score"] for d in done)
                bar.advance(1, f"best {best:.4f}")

    space = {_key(name): (tune.loguniform if log else tune.uniform)(lo, hi) for name, (lo, hi, log) in SPACE.items()}
    start = {_key(name): v for name, v in FlightParams().values().items() if name in SPACE}
    search = ConcurrencyLimiter(OptunaSearch(metric="score", mode="max", seed=seed, points_to_evaluate=[start]),
                                max_concurrent=max(1, int(ray.cluster_resources().get("CPU", cores()))))
    tuner = tune.Tuner(tune.with_parameters(fly_trial, n=n, seed=seed, wind_mps=wind_mps), param_space=space,
                       tune_config=tune.TuneConfig(search_alg=search, num_samples=trials, reuse_actors=True),
                       run_config=tune.RunConfig(storage_path=storage, name="beavis-tune", verbose=0,
                                                 callbacks=[Progress()]))
    try:
        with contextlib.redirect_stdout(sys.stderr):  # (Ray Tune prints its tables: stdout is the JSON's)
            grid = tuner.fit()
    finally:
        bar.close()
    errors = grid.errors
    if errors:
        raise EngineError(f"{len(errors)} of {trials} trials failed; the first: {errors[0]}")
    return done


def run_tune(trials: int = 48, n: int = 100, seed: int = 1000, wind_mps: float = 2.5, held_out_n: int = 500,
             held_out_seed: int = 0, quiet: bool = True) -> tuple[FlightParams, JsonObject]:
    """The best set found and the run's account. The search's best FINALISTS sets and the built-in
    one are flown again on a validation seed and the best there is chosen (the best of many noisy
    trials is flattered by its noise), then flown on the held-out seed beside the built-in set."""
    validation_seed = seed + SEED_GAP
    for other in (seed, validation_seed):
        if abs(other - held_out_seed) < SEED_GAP:
            raise EngineError(f"the training seeds {seed} and {validation_seed} and the held-out seed "
                              f"{held_out_seed} share draws: keep the held-out seed {SEED_GAP} from both")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="beavis-tune-") as storage:
        ray_runtime()
        t_ray = time.perf_counter() - t0
        done = _search(trials, n, seed, wind_mps, quiet, storage)
    t_search = time.perf_counter() - t0 - t_ray
    engine = Engine("ray", quiet=quiet, label="validation flights")
    built_in = {k: v for k, v in FlightParams().values().items() if k in SPACE}
    finalists = [d["values"] for d in sorted(done, key=lambda d: d["score"])[-FINALISTS:]] + [built_in]
    checked = engine.map([Task(fly_set, (v, n, validation_seed, wind_mps), 2 * n, f"finalist {i}")
                          for i, v in enumerate(finalists)])
    chosen = max(range(len(finalists)), key=lambda i: checked[i]["score"])
    params = FlightParams().with_values(finalists[chosen])
    engine.label = "held-out flights"
    before = held_out(held_out_n, held_out_seed, wind_mps, engine, None)
    after = held_out(held_out_n, held_out_seed, wind_mps, engine, params)
    flying = sum(d["trial_s"] for d in done)
    width = max(1, min(trials, cores()))
    account: JsonObject = {
        "campaign": "tune",
        "objective": f"recovered fraction at the tuning wind with no false alarm and no flight without a fault past "
                     f"{ALARM_MARGIN:g} of the alarm threshold at its 99th percentile; detection p90 the tie-break",
        "wind_mps": wind_mps, "trials": trials, "flights_per_trial": 2 * n, "seed": seed,
        "validation": {"seed": validation_seed, "finalists": [
            {**{k: round(c[k], 4) for k in RESULT_KEYS}, "built_in": v is built_in} for c, v in zip(
                checked, finalists, strict=True)], "chosen": "built-in" if finalists[chosen] is built_in else "tuned"},
        "held_out": {"n": held_out_n, "seed": held_out_seed, "built_in": _headline(before), "tuned": _headline(after)},
        "curve": [[round(d["score"], 4), round(max(e["score"] for e in done[:i + 1]), 4)] for i, d in enumerate(done)],
        "ray": {"start_s": round(t_ray, 2), "search_s": round(t_search, 2), "flying_s": round(flying, 2),
                "overhead_s": round(t_ray + t_search - flying / width, 2), "concurrent_trials": width,
                "reuse_actors": True},
        "values": params.values(),
        "space": {k: [lo, hi, "log" if log else "linear"] for k, (lo, hi, log) in SPACE.items()},
        "tunable": {s: list(keys) for s, keys in TUNABLE.items()},
    }
    return params, account


def _headline(fig: JsonObject) -> JsonObject:
    return {k: fig[k] for k in ("recovered_fraction", "false_alarms", "alarm_margin_p99", "alarm_margin_max",
                                "detect_p50_s",
                                "detect_p90_s", "missed", "isolation_accuracy", "fault_flights", "recovery_failures")}
