"""Sweep wall time with --jobs 2 against --jobs 1 (issue 4 target: ≥ 1.8× on 2 cores).

    python -m benchmarks.sweep [--runs 32] [--rounds 3] [--seeds 4] [--duration 10] [--jobs 2]

Each round runs the same tip-over β grid × seeds (β = 0.5, 1.0, ...; default 8 × 4 = 32 runs
of 10 s simulated) with ``--jobs 1`` and with ``--jobs N``, each into a fresh output folder
(nothing is resumed), checks that the rows are identical, and prints both wall times, their
ratio and the CPU seconds of each (the parent's for ``--jobs 1``, the workers' for ``--jobs
N``: their excess is the cost of running side by side). Then, in the same round, the
same-work reference (:func:`benchmarks.parallel_reference.same_work_ratio`): the same runs,
half in each of two independent forked processes, no pool — what the machine gives this work —
and two processes of bare ``mj_step`` for as long as the ``--jobs 1`` run
(:func:`benchmarks.parallel_reference.matched_bare_ratio`). The last lines have the medians of
the rounds' ratios, and the best of three short samples of bare ``mj_step`` in two processes
(the ceiling in the VM's good moments).

Why rounds: the 2-vCPU VM this is measured on has phases in which two processes get 1.4× and
others in which they get 1.9× (the bare and same-work references swing the same way within
minutes), so one long measurement of each ``--jobs`` compares two different machines. Rounds
alternate the three measurements, each round compares like with like, and the median keeps
one bad phase from deciding. The modules a run needs are imported before any timing starts, as
a ``sweep`` command has them by its first run either way.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from scenarios.library import load
from scenarios.pool import start_method, warm_up
from scenarios.sweep import SWEEP_WORKER_MODULES, plan_sweep, run_point, run_sweep

try:  # python -m benchmarks.sweep (repository root on sys.path)
    from benchmarks.parallel_reference import alternating_rounds, hardware_line, same_work_ratio
except ImportError:  # python benchmarks/sweep.py (this folder on sys.path)
    from parallel_reference import alternating_rounds, hardware_line, same_work_ratio


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32,
                    help="runs per round (β values 0.5, 1.0, ... × --seeds, rounded up)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (median kept)")
    ap.add_argument("--seeds", type=int, default=4, help="seed replicates per β")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    betas = max(1, -(-a.runs // a.seeds))
    grid = [("beta", [str(0.5 + 0.5 * i) for i in range(betas)])]
    fixed = [("duration_s", str(a.duration))]
    scenario = load("tip-over")
    plan = plan_sweep(scenario, grid, a.seeds, scenario.seed, fixed)
    fixed_t = tuple(fixed)

    def work(points):
        for p in points:
            run_point(scenario, fixed_t, p)

    warm_up(SWEEP_WORKER_MODULES)
    print(f"start method for --jobs {a.jobs}: {start_method()}; {len(plan)} runs of "
          f"{a.duration:g} s per round")

    def run(jobs):
        with tempfile.TemporaryDirectory() as d:
            return run_sweep(scenario, grid, Path(d), seeds=a.seeds, fixed=fixed, jobs=jobs)

    # the reference runs the sweep's own runs: half of them in each of two processes
    alternating_rounds("sweep", run, a.jobs, a.rounds, lambda: same_work_ratio(work, plan)[2])
    print(hardware_line())


if __name__ == "__main__":
    main()
