"""References for the parallel benchmarks: what the machine gives two processes.

:func:`matched_bare_ratio` (two processes of bare ``mj_step`` as long as the round's
one-process run), :func:`hardware_line` (the best of three short samples) and
:func:`same_work_ratio` (the benchmark's own work split in two fixed halves run by two
independent forked processes), plus CPU-time helpers; ratios are dimensionless, times in s.
Why three references: ``benchmarks/README.md``, "How the scripts measure".
"""

from __future__ import annotations

import multiprocessing
import resource
import statistics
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


MATCHED_MAX_S = 30.0
"""Longest one-process run of :func:`matched_bare_ratio`, s: the VM's phases last seconds to
minutes, so 30 s integrates them as a longer run would, and a round of the 120-episode bench
benchmark (≈ 60-80 s per ``--jobs 1`` run) does not grow by another two minutes."""


def matched_bare_ratio(serial_s: float) -> float:
    """Two processes of bare ``mj_step`` against one, sized so that the one-process run lasts
    about ``serial_s`` seconds (at most :data:`MATCHED_MAX_S`); one sample, like each round of
    a benchmark.

    The reference for a benchmark round that lasts that long. :func:`bare_step_ratio`'s short
    best-of-three samples (≈ 0.3 s each) catch the VM's good moments; a run of several seconds
    integrates its slow phases (measured here: 1.35-1.53× over 4 s halves in one slow phase,
    while best-of-three short samples still read 1.7-1.9×).
    """
    model, data = _bare_model()
    calibration = 2000
    steps = _matched_steps(serial_s, _bare_run(model, data, calibration) / calibration)
    serial = _bare_run(model, data, steps) + _bare_run(model, data, steps)
    return serial / _parallel(model, data, steps)


def _matched_steps(serial_s: float, per_step_s: float) -> int:
    """Steps per process so that the one-process run (two such runs in a row) lasts
    ``serial_s`` (at most :data:`MATCHED_MAX_S`, at least :data:`BARE_STEPS` steps)."""
    return max(BARE_STEPS, round(min(serial_s, MATCHED_MAX_S) / (2.0 * per_step_s)))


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


def _halves(items: Sequence[Any], cost: Callable[[Any], float] | None
            ) -> tuple[list, list]:
    """Two halves of ``items``: even and odd ones, or, with ``cost``, longest first each to
    the lighter half (as a pool's longest-first scheduling would balance them)."""
    if cost is None:
        return list(items[0::2]), list(items[1::2])
    halves: tuple[list, list] = ([], [])
    loads = [0.0, 0.0]
    for item in sorted(items, key=cost, reverse=True):
        k = 0 if loads[0] <= loads[1] else 1
        halves[k].append(item)
        loads[k] += cost(item)
    return halves


def same_work_ratio(work: Callable[[Sequence[Any]], object], items: Sequence[Any],
                    cost: Callable[[Any], float] | None = None) -> tuple[float, float, float]:
    """(one process runs ``items``, s; two independent processes run half each at once, s;
    ratio).

    ``work(items)`` runs a list of work items (runs, episodes) in the calling process. The
    halves are the even and odd items, or balanced by ``cost`` (an estimate of each item's
    time) when given: an unbalanced split would cap the reference below what a longest-first
    scheduler reaches. ``work`` first runs the first item once (imports, first compile), so
    both timings start warm; the children are forked after that and wait on a barrier; the
    parallel time runs from the first start to the last end.
    """
    from scenarios.blas_threads import blas_thread_limit

    halves = _halves(items, cost)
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


def alternating_rounds(what: str, run: Callable[[int], object], jobs: int, rounds: int,
                       reference: Callable[[], float], target: str = "≥ 1.8×"
                       ) -> tuple[list[float], list[float], list[float]]:
    """Time ``run(1)`` against ``run(jobs)``, then ``reference()`` (a same-work ratio) and
    :func:`matched_bare_ratio` (bare physics as long as ``run(1)``), in each of ``rounds``
    rounds; print each round and the medians (``target``: the speed-up's, as printed); return
    the rounds' (speed-ups, same-work references, bare ratios).

    ``run(j)`` does the benchmark's whole workload with ``j`` jobs and returns something the
    two runs must agree on exactly (rows, or the repr of the results); a difference stops the
    benchmark. Rounds alternate the four measurements because this VM's two-process
    throughput swings within minutes: each round compares like with like, and the median
    keeps one bad phase from deciding.
    """
    ratios, references, bares = [], [], []
    for r in range(rounds):
        walls, cpus, results = {}, {}, {}
        for j in (1, jobs):
            clock = CpuClock().start()
            results[j] = run(j)
            walls[j], own, children = clock.read()
            cpus[j] = (own, children)
        if results[1] != results[jobs]:
            raise SystemExit(f"{what} results differ between --jobs 1 and --jobs {jobs}")
        t1, tn = walls[1], walls[jobs]
        c1 = cpus[1][0]
        parent, workers = cpus[jobs]
        ratio = reference()
        bare = matched_bare_ratio(t1)
        ratios.append(t1 / tn)
        references.append(ratio)
        bares.append(bare)
        print(f"round {r + 1}: --jobs 1 {t1:.2f} s, --jobs {jobs} {tn:.2f} s, speed-up "
              f"{t1 / tn:.2f}× | CPU: --jobs 1 {c1:.2f} s, workers {workers:.2f} s "
              f"({workers / c1:.3f}×), parent {parent:.2f} s | same-work reference "
              f"{ratio:.2f}×, bare mj_step of the same length {bare:.2f}×")
    print(f"median of {rounds} rounds: {what} speed-up {statistics.median(ratios):.2f}× "
          f"(target {target}), same-work reference {statistics.median(references):.2f}×, bare "
          f"mj_step of the same length {statistics.median(bares):.2f}×")
    return ratios, references, bares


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
