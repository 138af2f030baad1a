"""Sweep wall time with --jobs 2 against --jobs 1 (issue 4 target: ≥ 1.8× on 2 cores).

    python -m benchmarks.sweep [--runs 64] [--seeds 8] [--duration 10] [--jobs 2]

Runs the same tip-over β grid × seeds (β = 0.5, 1.0, ...; default 8 × 8 = 64 runs of 10 s
simulated, ≈ 70 s in all on 2 idle cores) with ``--jobs 1`` and with ``--jobs N``, each into
a fresh output folder (nothing is resumed), checks that the rows are identical, and prints both
wall times, their ratio, the CPU seconds of each (the parent's for ``--jobs 1``, the workers'
for ``--jobs N``: their excess is the cost of running side by side) and, measured in the same
run before and after, the ratio of two processes of bare ``mj_step`` (the most the hardware
gives, see ``benchmarks/parallel_reference.py``). The modules a run needs are imported before
either timing starts, as a ``sweep`` command has them by its first run either way. Wall times
are only meaningful on an otherwise idle machine; CPU seconds are steadier under load, though
other jobs sharing the cores inflate them too (up to ≈ 1.3× seen).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from scenarios.library import load
from scenarios.pool import start_method, warm_up
from scenarios.sweep import SWEEP_WORKER_MODULES, run_sweep

try:  # python -m benchmarks.sweep (repository root on sys.path)
    from benchmarks.parallel_reference import CpuClock, hardware_line
except ImportError:  # python benchmarks/sweep.py (this folder on sys.path)
    from parallel_reference import CpuClock, hardware_line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64,
                    help="runs in all (β values 0.5, 1.0, ... × --seeds, rounded up)")
    ap.add_argument("--seeds", type=int, default=8, help="seed replicates per β")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    betas = max(1, -(-a.runs // a.seeds))
    grid = [("beta", [str(0.5 + 0.5 * i) for i in range(betas)])]
    fixed = [("duration_s", str(a.duration))]
    warm_up(SWEEP_WORKER_MODULES)
    print(hardware_line())
    print(f"start method for --jobs {a.jobs}: {start_method()}")
    walls, cpus, rows = {}, {}, {}
    for jobs in (1, a.jobs):
        with tempfile.TemporaryDirectory() as d:
            clock = CpuClock().start()
            rows[jobs] = run_sweep(load("tip-over"), grid, Path(d), seeds=a.seeds, fixed=fixed,
                                   jobs=jobs)
            walls[jobs], own, children = clock.read()
            cpus[jobs] = (own, children)
    if rows[1] != rows[a.jobs]:
        raise SystemExit("results differ between --jobs values")
    n = len(rows[1])
    t1, tn = walls[1], walls[a.jobs]
    print(f"{n} runs of {a.duration:g} s: --jobs 1 {t1:.2f} s, --jobs {a.jobs} {tn:.2f} s, "
          f"speed-up {t1 / tn:.2f}×")
    c1 = cpus[1][0]
    parent, workers = cpus[a.jobs]
    print(f"CPU: --jobs 1 {c1:.2f} s; --jobs {a.jobs} workers {workers:.2f} s "
          f"({workers / c1:.3f}× of --jobs 1), parent {parent:.2f} s; if the workers shared the "
          f"work evenly and never waited: speed-up {a.jobs * c1 / workers:.2f}× at most")
    print(hardware_line())


if __name__ == "__main__":
    main()
