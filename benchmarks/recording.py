"""Recording overhead: the same run with and without the rerun recording (target ≤ 20 %).

    python -m benchmarks.recording [--scenario hill-climb] [--repeat 7]

"Without" = ``run_scenario`` alone; "with" = ``run_scenario(body_every=10)`` (body poses
sampled for the 3-D view) plus ``record_run`` writing the ``.rrd``. Each repeat runs both, in
alternating order (so a slow phase of a shared machine does not always hit the same one), and
gives one paired ratio; the script prints the median of those ratios, and the writing time
against the plain run (the part of the overhead that is pure extra work). "With" does strictly
more work than "without", so a negative overhead only says the machine was noisier than the
difference.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from scenarios.library import load
from scenarios.recording import record_run
from scenarios.runner import run_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="hill-climb")
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    s = load(a.scenario)
    ratios, plain, write = [], [], []
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.repeat):
            def without() -> float:
                t0 = time.perf_counter()
                run_scenario(s)
                return time.perf_counter() - t0

            def with_recording(i: int = i) -> tuple[float, float]:
                t0 = time.perf_counter()
                r = run_scenario(s, body_every=10)
                t1 = time.perf_counter()
                record_run(r, Path(d) / f"run{i}.rrd")
                t2 = time.perf_counter()
                return t2 - t0, t2 - t1

            if i % 2 == 0:
                p = without()
                w, wr = with_recording()
            else:
                w, wr = with_recording()
                p = without()
            ratios.append(w / p)
            plain.append(p)
            write.append(wr)
        size = (Path(d) / "run0.rrd").stat().st_size
    p = statistics.median(plain)
    print(f"{a.scenario} ({s.duration_s} s simulated): without recording {p:.3f} s (median of "
          f"{a.repeat}); writing the .rrd {statistics.median(write):.3f} s "
          f"({100 * statistics.median(write) / p:.1f} % of the run, {size / 1e6:.1f} MB); "
          f"overhead, median of paired ratios {100 * (statistics.median(ratios) - 1):+.1f} % "
          f"(pairs {min(ratios) - 1:+.1%} to {max(ratios) - 1:+.1%})")


if __name__ == "__main__":
    main()
