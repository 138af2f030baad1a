"""Run a list of scenario variants in parallel and keep their full results (report, demo)."""

from __future__ import annotations

from collections.abc import Sequence

from scenarios.blas_threads import blas_thread_limit
from scenarios.params import apply_params
from scenarios.pool import process_pool
from scenarios.runner import RunResult, run_scenario
from scenarios.scenario import Scenario
from wheelchair_env.errors import ConfigError


def _run(scenario: Scenario, assignments: tuple, body_every: int) -> RunResult:
    s, values = apply_params(scenario, assignments)
    return run_scenario(s, values, body_every=body_every)


def run_variants(variants: Sequence[tuple[Scenario, Sequence[tuple[str, str]]]], jobs: int = 1,
                 body_every: int = 0) -> list[RunResult]:
    """Run ``(scenario, [(key, text), ...])`` variants; results in the given order.

    Every variant is validated first (a bad value raises ConfigError before any run), and
    ``jobs`` must be an integer ≥ 1.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError("jobs", jobs, "an integer ≥ 1")
    items = [(s, tuple(a)) for s, a in variants]
    for s, a in items:
        apply_params(s, a)
    if jobs <= 1 or len(items) <= 1:
        with blas_thread_limit(1):  # as in the pool's workers (scenarios.blas_threads)
            return [_run(s, a, body_every) for s, a in items]
    with process_pool(min(jobs, len(items)), modules=("scenarios.runner",)) as ex:
        futures = [ex.submit(_run, s, a, body_every) for s, a in items]
        return [f.result() for f in futures]
