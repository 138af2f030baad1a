"""Hardware reference for the parallel benchmarks: two processes of bare ``mj_step`` vs one.

The best ``--jobs 2`` can do is what the machine gives two processes doing pure physics at
once: two vCPUs of a VM may share a physical core or cache and memory bandwidth, so that ratio
is below 2 (1.75-1.9× measured on this project's 2-core VM). ``benchmarks/sweep.py`` and
``benchmarks/tasks.py`` print it next to their own ratio, measured in the same run, so the two
can be compared under the same load.

Bare ``mj_step`` has a tiny working set; a run of this testbed also has the interpreter, numpy
and the controller in the caches. :func:`same_work_ratio` is the reference for that: the
benchmark's own work split in two halves, run one after the other in this process and then by
two independent forked processes at once (no pool, no inter-process traffic, no shared
results): the ratio no scheduler of that work can beat on this machine.

Also CPU-time accounting helpers: wall ratios are meaningless while other jobs share the
machine; CPU seconds are steadier (sharing a core with them still inflates CPU seconds).
"""

from __future__ import annotations

import multiprocessing
import resource
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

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


def _work_child(work: Callable[[Sequence[Any]], object], items: Sequence[Any], barrier,
                out) -> None:
    from scenarios.blas_threads import blas_thread_limit

    with blas_thread_limit(1):  # as in the pool's workers
        barrier.wait()
        start = time.perf_counter()
        work(items)
        out.put((start, time.perf_counter()))


def same_work_ratio(work: Callable[[Sequence[Any]], object],
                    items: Sequence[Any]) -> tuple[float, float, float]:
    """(one process runs ``items``, s; two independent processes run half each at once, s;
    ratio).

    ``work(items)`` runs a list of work items (runs, episodes) in the calling process. The
    halves are the even and odd items. ``work`` first runs the first item once (imports,
    first compile), so both timings start warm; the children are forked after that and wait
    on a barrier; the parallel time runs from the first start to the last end.
    """
    from scenarios.blas_threads import blas_thread_limit

    halves = (items[0::2], items[1::2])
    with blas_thread_limit(1):  # as on the in-process --jobs 1 path
        work(items[:1])
        start = time.perf_counter()
        for half in halves:
            work(half)
        serial = time.perf_counter() - start
    ctx = multiprocessing.get_context("fork")
    barrier, out = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_work_child, args=(work, half, barrier, out))
             for half in halves]
    for p in procs:
        p.start()
    spans = [out.get() for _ in procs]
    for p in procs:
        p.join()
    parallel = max(e for _, e in spans) - min(s for s, _ in spans)
    return serial, parallel, serial / parallel


def same_work_line(work: Callable[[Sequence[Any]], object], items: Sequence[Any],
                   what: str) -> str:
    """One line with :func:`same_work_ratio` of ``items``, measured now."""
    serial, parallel, ratio = same_work_ratio(work, items)
    return (f"same-work reference, {len(items)} {what} in two independent processes: one "
            f"process {serial:.2f} s, two at once {parallel:.2f} s, ratio {ratio:.2f}× (the "
            "most any scheduler gets from this machine for this work)")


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
