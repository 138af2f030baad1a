"""Hardware reference for the parallel benchmarks: two processes of bare ``mj_step`` vs one.

The best ``--jobs 2`` can do is what the machine gives two processes doing pure physics at
once: two vCPUs of a VM may share a physical core or cache and memory bandwidth, so that ratio
is below 2 (1.75-1.9× measured on this project's 2-core VM). ``benchmarks/sweep.py`` and
``benchmarks/tasks.py`` print it next to their own ratio, measured in the same run, so the two
can be compared under the same load.

Also CPU-time accounting helpers: wall ratios are meaningless while other jobs share the
machine; CPU seconds are steadier (sharing a core with them still inflates CPU seconds).
"""

from __future__ import annotations

import multiprocessing
import resource
import time
from dataclasses import dataclass

import mujoco

from wheelchair_env.env import WheelchairEnv

BARE_STEPS = 20_000
"""Physics steps per process of the reference (≈ 0.6-1 s of CPU each on this model)."""

REPEATS = 3
"""Serial and parallel timings alternate this many times; the fastest of each is kept (a burst
of load from elsewhere then spoils one sample, not the ratio)."""


def _bare_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    env = WheelchairEnv()
    env.reset(seed=0)
    return env.model, env.data


def _bare_run(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    d = mujoco.MjData(model)
    mujoco.mj_copyData(d, model, data)
    start = time.perf_counter()
    mujoco.mj_step(model, d, nstep=steps)
    return time.perf_counter() - start


def _bare_child(model, data, steps: int, barrier, out) -> None:
    barrier.wait()
    start = time.perf_counter()
    _bare_run(model, data, steps)
    out.put((start, time.perf_counter()))


def bare_step_ratio(steps: int = BARE_STEPS,
                    repeats: int = REPEATS) -> tuple[float, float, float]:
    """(one process, 2 × ``steps`` in a row, s; two processes of ``steps`` at once, s; ratio),
    fastest of ``repeats`` alternating samples.

    Start-up is excluded: the two forked children wait on a barrier, and the parallel time runs
    from the first start to the last end.
    """
    model, data = _bare_model()
    serial = parallel = float("inf")
    for _ in range(repeats):
        serial = min(serial, _bare_run(model, data, steps) + _bare_run(model, data, steps))
        parallel = min(parallel, _parallel(model, data, steps))
    return serial, parallel, serial / parallel


def _parallel(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    ctx = multiprocessing.get_context("fork")
    barrier, out = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_bare_child, args=(model, data, steps, barrier, out))
             for _ in range(2)]
    for p in procs:
        p.start()
    spans = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return max(e for _, e in spans) - min(s for s, _ in spans)


@dataclass
class CpuClock:
    """Wall, this process's CPU and its reaped children's CPU since ``start()``, s."""

    wall0: float = 0.0
    cpu0: float = 0.0
    child0: float = 0.0

    @staticmethod
    def _children() -> float:
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    def start(self) -> CpuClock:
        """Start (or restart) the clock; returns self."""
        self.wall0 = time.perf_counter()
        self.cpu0 = time.process_time()
        self.child0 = self._children()
        return self

    def read(self) -> tuple[float, float, float]:
        """(wall, own CPU, children's CPU) since start, s (children: once joined)."""
        return (time.perf_counter() - self.wall0, time.process_time() - self.cpu0,
                self._children() - self.child0)


def hardware_line() -> str:
    """One line with the bare two-process ratio, measured now."""
    serial, parallel, ratio = bare_step_ratio()
    return (f"hardware reference, bare mj_step {BARE_STEPS} steps × 2 (best of {REPEATS}): one "
            f"process "
            f"{serial:.2f} s, two processes {parallel:.2f} s, ratio {ratio:.2f}×")
