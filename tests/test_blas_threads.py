"""One BLAS thread per simulation process: the limit applies, is restored, and reaches workers."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (loads SciPy's own OpenBLAS too)

from scenarios.blas_threads import _openblas_handles, blas_thread_limit, set_blas_threads
from scenarios.pool import process_pool


def _counts() -> list[int]:
    """Module-level (picklable): the thread count of every loaded OpenBLAS."""
    return [int(get()) for _, get in _openblas_handles()]


needs_openblas = pytest.mark.skipif(not _openblas_handles(),
                                    reason="no OpenBLAS found in this process")


@needs_openblas
def test_the_limit_holds_inside_the_block_and_is_restored_after():
    """Asserts that every OpenBLAS runs 1 thread in the block and its old count after."""
    original = set_blas_threads(2)  # a known count other than 1, whatever the machine's
    try:
        with blas_thread_limit(1):
            assert _counts() == [1] * len(original)
            np.testing.assert_array_equal(np.linalg.inv(np.eye(3) * 2.0), np.eye(3) * 0.5)
        assert _counts() == [2] * len(original)
    finally:
        for (setter, _), n in zip(_openblas_handles(), original, strict=True):
            setter(n)


@needs_openblas
def test_pool_workers_run_one_blas_thread():
    """Asserts that a pool worker's OpenBLAS libraries are set to one thread each."""
    with process_pool(1, modules=("numpy", "scipy.linalg")) as pool:
        counts = pool.submit(_counts).result()
    assert counts and counts == [1] * len(counts)
