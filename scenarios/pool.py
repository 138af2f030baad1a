"""Worker-process pools for sweeps, batches and benchmarks: cheap, safe start-up; warm workers.

Start method (:func:`start_method`):

* ``fork`` when the platform has it and this process runs one thread only. A forked worker
  starts in milliseconds and inherits every module the parent imported (numpy, MuJoCo, Gymnasium,
  SciPy via filterpy ...), where a ``spawn``-ed one re-imports them: ≈ 1.5-2 s of CPU per worker
  measured here, serial before its first run. Forking a process that runs other threads (a tqdm
  monitor, a Dask client, rerun's sender) can copy a lock held by one of them and deadlock the
  child, so fork is used only while :func:`threading.active_count` is 1 and no module of
  :data:`NATIVE_THREAD_MODULES` is imported (their threads are native, invisible to
  ``threading``). OpenBLAS's own helper threads are native too, but OpenBLAS quiesces them
  around a fork (``pthread_atfork``), so NumPy and SciPy do not prevent it. Python 3.11's
  ``ProcessPoolExecutor`` with a fork context launches all its workers at the first ``submit``,
  before its own manager thread starts, so call :func:`process_pool` and submit before starting
  any thread (a progress bar) in the parent.
* else ``forkserver`` (a clean single-threaded server process forks the workers; the warm-up
  modules are preloaded into it, so it pays the imports once, not once per worker);
* else ``spawn``.

Each worker runs one BLAS thread (:mod:`scenarios.blas_threads`: OpenBLAS's helper threads
spin on the core the other worker needs and gain nothing on this project's tiny matrices).

Results never depend on the start method: every run and episode is seeded from its own seed
(nothing is drawn from state inherited from the parent), and the tests compare ``--jobs 2``
with the in-process run bit for bit.
"""

from __future__ import annotations

import importlib
import multiprocessing
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from scenarios.blas_threads import set_blas_threads
from wheelchair_core.errors import check_range

WARM_MODULES: tuple[str, ...] = (
    "numpy", "mujoco", "gymnasium", "controllers", "scenarios.runner", "scenarios.evaluation",
    "wheelchair_env.tasks.envs",
)
"""Modules every worker needs (the env, the controllers and their filterpy/SciPy imports, the
task envs): imported in the parent before a fork, preloaded into a forkserver, or imported by
the worker initializer after a spawn, so no run pays for them."""


NATIVE_THREAD_MODULES: tuple[str, ...] = ("rerun",)
"""Modules that run native threads once used (rerun's SDK streams from Rust threads): while one
is imported, workers are not forked."""


def start_method() -> str:
    """``"fork"`` when available and this process has one thread, else ``"forkserver"`` when
    available, else ``"spawn"`` (see the module docstring)."""
    methods = multiprocessing.get_all_start_methods()
    native = any(name in sys.modules for name in NATIVE_THREAD_MODULES)
    if "fork" in methods and threading.active_count() == 1 and not native:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def warm_up(modules: Sequence[str] = WARM_MODULES) -> None:
    """Import ``modules`` (a no-op for those already imported, e.g. inherited by a fork)."""
    for name in modules:
        importlib.import_module(name)


def _init_worker(modules: tuple[str, ...], blas_threads: int | None,
                 initializer: Callable[..., Any] | None, initargs: tuple) -> None:
    warm_up(modules)  # first, so that the BLAS libraries below are loaded
    if blas_threads is not None:
        set_blas_threads(blas_threads)
    if initializer is not None:
        initializer(*initargs)


def process_pool(jobs: int, *, initializer: Callable[..., Any] | None = None,
                 initargs: tuple = (), modules: Sequence[str] = WARM_MODULES,
                 method: str | None = None,
                 blas_threads: int | None = 1) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``jobs`` warm workers.

    Args:
        jobs: worker processes, 1-256.
        initializer: run once in each worker after the warm-up imports (e.g. to create the
            worker's env cache); must be a module-level function.
        initargs: its arguments.
        modules: modules imported before any task runs (see :data:`WARM_MODULES`).
        method: start method; None chooses with :func:`start_method`.
        blas_threads: OpenBLAS threads per worker (None: leave the library's default).
    """
    check_range("jobs", jobs, 1, 256)
    modules = tuple(modules)
    method = start_method() if method is None else method
    ctx = multiprocessing.get_context(method)
    if method == "fork":
        warm_up(modules)  # imported once here, shared by the children copy-on-write
    elif method == "forkserver":
        ctx.set_forkserver_preload(list(modules))
    return ProcessPoolExecutor(max_workers=int(jobs), mp_context=ctx, initializer=_init_worker,
                               initargs=(modules, blas_threads, initializer, tuple(initargs)))


__all__ = ["NATIVE_THREAD_MODULES", "WARM_MODULES", "process_pool", "start_method", "warm_up"]
