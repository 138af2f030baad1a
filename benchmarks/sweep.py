"""Sweep wall time against bare MuJoCo on the same physics steps, and --jobs 2 against --jobs 1.

    python -m benchmarks.sweep [--rounds 3] [--seeds 4] [--duration 10] [--jobs 2]
                               [--batch-size 32]

The workload: 64 ten-second ``hill-climb`` runs (slope_deg 2-5 × rider_mass_kg 60-105 × 4
seeds), one controller spec, so every worker batch is one lockstep ``ChairBatch``. Prints (a)
µs per simulated chair-step of ``--jobs 1`` against bare ``mj_step`` replaying the runs'
physics steps (target ≤ 1.4×) and (b) ``--jobs N`` against ``--jobs 1`` with the references
of :mod:`benchmarks.parallel_reference` (target ≥ 1.7×, or within 5 % of bare). How it
measures: ``benchmarks/README.md``, "How the scripts measure".
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from scenarios.blas_threads import blas_thread_limit
from scenarios.library import load
from scenarios.params import apply_params
from scenarios.pool import start_method, warm_up
from scenarios.runner import run_scenarios
from scenarios.sweep import (
    DEFAULT_BATCH_SIZE,
    SWEEP_WORKER_MODULES,
    plan_sweep,
    run_points,
    run_sweep,
    split_batches,
)

try:  # python -m benchmarks.sweep (repository root on sys.path)
    from benchmarks.bare_replay import replay_seconds, snapshot
    from benchmarks.parallel_reference import alternating_rounds, hardware_line, same_work_ratio
except ImportError:  # python benchmarks/sweep.py (this folder on sys.path)
    from bare_replay import replay_seconds, snapshot
    from parallel_reference import alternating_rounds, hardware_line, same_work_ratio

SCENARIO = "hill-climb"
GRID = [("slope_deg", ["2", "3", "4", "5"]), ("rider_mass_kg", ["60", "75", "90", "105"])]
"""16 grid points × ``--seeds`` (4): 64 runs of one controller spec."""


class _Recorder:
    """A run hook keeping each chair's start state and its controls after every step."""

    def __init__(self) -> None:
        self.batch = None
        self.starts: list[mujoco.MjData] = []
        self.controls: list[list[np.ndarray]] = []

    def __call__(self, batch, i: int, stepped: np.ndarray) -> None:
        if i < 0:
            self.batch = batch
            self.starts = [snapshot(m, d) for m, d in zip(batch.models, batch.datas,
                                                          strict=True)]
            self.controls = [[] for _ in range(batch.n)]
            return
        datas = batch.datas
        for j in np.flatnonzero(stepped).tolist():
            self.controls[j].append(datas[j].ctrl.copy())


def bare_seconds(scenario, fixed: tuple, batches) -> tuple[float, int]:
    """(s of bare ``mj_step`` over the physics steps of every run of ``batches``, chair-steps)
    on this core; each batch is run once more to record its controls."""
    total, steps = 0.0, 0
    for points in batches:
        made = [apply_params(scenario, [*fixed, *p.assignments, ("seed", str(p.seed))])[0]
                for p in points]
        rec = _Recorder()
        run_scenarios(made, on_step=rec)
        b = rec.batch
        for j in range(b.n):
            controls = np.array(rec.controls[j])
            total += replay_seconds(b.models[j], rec.starts[j], controls, b.n_substeps,
                                    b.datas[j].qpos.copy())
            steps += len(controls)
    return total, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (median kept)")
    ap.add_argument("--seeds", type=int, default=4, help="seed replicates per grid point")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--batch-size", type=int, default=DEFAULT_BATCH_SIZE)
    a = ap.parse_args()
    scenario = load(SCENARIO)
    fixed = (("duration_s", str(a.duration)),)
    plan = plan_sweep(scenario, GRID, a.seeds, scenario.seed, fixed)
    warm_up(SWEEP_WORKER_MODULES)
    print(f"{SCENARIO}: {len(plan)} runs of {a.duration:g} s, batch size {a.batch_size}; "
          f"start method for --jobs {a.jobs}: {start_method()}")

    def run(jobs: int):
        with tempfile.TemporaryDirectory() as d:
            return run_sweep(scenario, GRID, Path(d), seeds=a.seeds, base_seed=scenario.seed,
                             fixed=fixed, jobs=jobs, batch_size=a.batch_size)

    # (a) --jobs 1 against bare physics of the same steps
    with blas_thread_limit(1):
        start = time.perf_counter()
        run(1)
        wall = time.perf_counter() - start
        bare, steps = bare_seconds(scenario, fixed, split_batches(plan, 1, a.batch_size))
    print(f"(a) --jobs 1: {wall:.2f} s for {steps} chair-steps, {wall / steps * 1e6:.1f} µs "
          f"per chair-step; bare mj_step replay {bare / steps * 1e6:.1f} µs; ratio "
          f"{wall / bare:.2f}× (target ≤ 1.4×)")

    # (b) --jobs N against --jobs 1, with the same-work and bare references
    def work(points):
        for b in split_batches(points, 1, a.batch_size):
            run_points(scenario, fixed, b)

    ratios, references, bares = alternating_rounds(
        "sweep", run, a.jobs, a.rounds, lambda: same_work_ratio(work, plan)[2],
        target="≥ 1.7× or within 5 % of bare")
    speedup, bare2 = statistics.median(ratios), statistics.median(bares)
    print(f"(b) --jobs {a.jobs}: {speedup:.2f}× (target ≥ 1.7×, or within 5 % of bare "
          f"{bare2:.2f}×: {speedup / bare2:.3f} of it); same-work reference "
          f"{statistics.median(references):.2f}×")
    print(hardware_line())


if __name__ == "__main__":
    main()
