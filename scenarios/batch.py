"""Run a list of scenario variants in lockstep batches, in parallel, and keep their full
results (report, demo)."""

from __future__ import annotations

from collections.abc import Sequence

from scenarios.blas_threads import blas_thread_limit
from scenarios.params import apply_params
from scenarios.pool import process_pool
from scenarios.runner import RunResult, run_scenarios
from scenarios.scenario import Scenario
from wheelchair_core.errors import ConfigError


def _run(items: Sequence[tuple[Scenario, tuple]], body_every: int) -> list[RunResult]:
    made = [apply_params(s, a) for s, a in items]
    return run_scenarios([s for s, _ in made], [values for _, values in made], body_every)


def balanced_batches(durations_s: Sequence[float], batches: int) -> list[list[int]]:
    """Indices of ``durations_s`` (simulated s per run) in ``batches`` batches of about equal
    total simulated time (longest run first, each to the batch with the least so far); each
    batch ascending, empty ones dropped."""
    out: list[list[int]] = [[] for _ in range(max(1, batches))]
    load = [0.0] * len(out)
    for i in sorted(range(len(durations_s)), key=lambda i: -durations_s[i]):
        k = load.index(min(load))
        out[k].append(i)
        load[k] += durations_s[i]
    return [sorted(b) for b in out if b]


def run_variants(variants: Sequence[tuple[Scenario, Sequence[tuple[str, str]]]], jobs: int = 1,
                 body_every: int = 0) -> list[RunResult]:
    """Run ``(scenario, [(key, text), ...])`` variants; results in the given order.

    Every variant is validated first (a bad value raises ConfigError before any run), and
    ``jobs`` must be an integer ≥ 1. The variants are stepped together: all in one batch in
    this process for ``jobs = 1``, else in ``jobs`` batches of about equal simulated time
    (:func:`balanced_batches`), one per worker process. Results do not depend on ``jobs``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError("jobs", jobs, "an integer ≥ 1")
    items = [(s, tuple(a)) for s, a in variants]
    durations = [apply_params(s, a)[0].duration_s for s, a in items]
    if jobs <= 1 or len(items) <= 1:
        with blas_thread_limit(1):  # as in the pool's workers (scenarios.blas_threads)
            return _run(items, body_every)
    batches = balanced_batches(durations, jobs)
    results: dict[int, RunResult] = {}
    with process_pool(len(batches), modules=("scenarios.runner",)) as ex:
        futures = [ex.submit(_run, [items[i] for i in b], body_every) for b in batches]
        for b, f in zip(batches, futures, strict=True):
            results.update(zip(b, f.result(), strict=True))
    return [results[i] for i in range(len(items))]
