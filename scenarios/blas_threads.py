"""One BLAS thread per simulation process: parallelism comes from processes, not from OpenBLAS.

NumPy's and SciPy's wheels each bundle an OpenBLAS that starts one thread per core. The
matrices here are tiny (the controllers' 2-6 state models: ``expm``, the discrete Riccati
equation, the Kalman filter), far too small to gain from threads, yet OpenBLAS wakes its
helper threads and lets them spin: measured on the 2-core VM, a 10 s tip-over run costs
1.33 s of CPU with the default threads and 1.10 s with one, and building a run's controller
0.12 s against 0.026 s. In a two-worker pool that spinning lands on the core the other worker
needs. Results do not change with the thread count (a sweep and 12 bench episodes compared
byte for byte), but the thread count is set the same for ``--jobs 1`` (in-process, restored
afterwards) as in the workers, so both run one configuration.

Only OpenBLAS is handled (the bundled BLAS of the NumPy/SciPy wheels this project installs),
found among the shared objects loaded into this process (``/proc/self/maps``, Linux); elsewhere
nothing is changed. ``threadpoolctl`` does the same for every BLAS/OpenMP runtime, were it a
dependency.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Iterator
from contextlib import contextmanager

_NAMES: tuple[tuple[str, str], ...] = (
    ("openblas_set_num_threads", "openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
)
"""(setter, getter) symbol names of OpenBLAS builds: plain, 64-bit-integer (``64_``) and the
``scipy_`` prefixed builds of the NumPy ≥ 2 and SciPy wheels."""

_MAPS = "/proc/self/maps"


def _openblas_handles() -> list[tuple[ctypes._CFuncPtr, ctypes._CFuncPtr]]:
    """(set, get) functions of every OpenBLAS loaded into this process."""
    if not os.path.exists(_MAPS):
        return []
    with open(_MAPS, encoding="utf-8", errors="replace") as fh:
        paths = sorted({line.split()[-1] for line in fh
                        if "openblas" in line.lower() and ".so" in line})
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)  # already loaded: the same handle, nothing new is loaded
        except OSError:
            continue
        for set_name, get_name in _NAMES:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes, setter.restype = [ctypes.c_int], None
                getter.argtypes, getter.restype = [], ctypes.c_int
                out.append((setter, getter))
                break
    return out


def set_blas_threads(n: int) -> list[int]:
    """Set every loaded OpenBLAS to ``n`` threads; returns the previous counts (same order)."""
    previous = []
    for setter, getter in _openblas_handles():
        previous.append(int(getter()))
        setter(int(n))
    return previous


@contextmanager
def blas_thread_limit(n: int = 1) -> Iterator[None]:
    """Run the block with ``n`` OpenBLAS threads, then restore the previous counts."""
    handles = _openblas_handles()
    previous = [int(get()) for _, get in handles]
    for setter, _ in handles:
        setter(int(n))
    try:
        yield
    finally:
        for (setter, _), count in zip(handles, previous, strict=True):
            setter(count)


__all__ = ["blas_thread_limit", "set_blas_threads"]
