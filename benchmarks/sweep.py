"""Sweep wall time with --jobs 2 against --jobs 1 (issue 4 target: ≥ 1.8× on 2 cores).

    python -m benchmarks.sweep [--runs 8] [--duration 3]

Runs the same tip-over β grid twice (fresh output folders, so nothing is resumed) and prints
both wall times and their ratio. Timings are only meaningful on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from scenarios.library import load
from scenarios.sweep import run_sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="number of runs (even)")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated s per run")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    grid = [("beta", [str(0.5 + 0.5 * i) for i in range(a.runs // 2)])]
    fixed = [("duration_s", str(a.duration))]
    times = {}
    rows = {}
    for jobs in (1, a.jobs):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            rows[jobs] = run_sweep(load("tip-over"), grid, Path(d), seeds=2, fixed=fixed,
                                   jobs=jobs)
            times[jobs] = time.perf_counter() - t0
    assert rows[1] == rows[a.jobs], "results differ between --jobs values"
    print(f"{len(rows[1])} runs of {a.duration} s: --jobs 1 {times[1]:.2f} s, "
          f"--jobs {a.jobs} {times[a.jobs]:.2f} s, speed-up {times[1] / times[a.jobs]:.2f}×")


if __name__ == "__main__":
    main()
