"""Recording overhead: the same run with and without the rerun recording (target ≤ 20 %).

    python -m benchmarks.recording [--scenario hill-climb] [--repeat 3]

"Without" = ``run_scenario`` alone; "with" = ``run_scenario(body_every=10)`` (body poses
sampled for the 3-D view) plus ``record_run`` writing the ``.rrd``. Best of ``--repeat``
(the minimum is the least disturbed by other load on the machine).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from scenarios.library import load
from scenarios.recording import record_run
from scenarios.runner import run_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="hill-climb")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    s = load(a.scenario)
    plain, rec, write = [], [], []
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.repeat):
            t0 = time.perf_counter()
            run_scenario(s)
            t1 = time.perf_counter()
            r = run_scenario(s, body_every=10)
            t2 = time.perf_counter()
            record_run(r, Path(d) / f"run{i}.rrd")
            t3 = time.perf_counter()
            plain.append(t1 - t0)
            rec.append(t3 - t1)
            write.append(t3 - t2)
        size = (Path(d) / "run0.rrd").stat().st_size
    p, w = min(plain), min(rec)
    print(f"{a.scenario} ({s.duration_s} s simulated): without recording {p:.3f} s, with "
          f"{w:.3f} s (writing the .rrd {min(write):.3f} s, {size / 1e6:.1f} MB); "
          f"overhead {100 * (w / p - 1):+.1f} %")


if __name__ == "__main__":
    main()
