"""The batch of chairs: what a controller was reset with, and the one matrix-vector product.

Every controller part works on N chairs at once, batch axis first: per-chair parameters are
arrays of shape (N,) (or (N, ...)), per-chair signals (N,) or (N, 2). One chair is the batch of
one. Chair i's numbers must not depend on N (``docs/ARCHITECTURE.md``), so:

* every operation is elementwise along the batch axis (IEEE +, −, ×, ÷ are correctly rounded
  whatever the SIMD width, so an elementwise result does not depend on the array's length);
* a matrix-vector product over the batch is :func:`matvec`, a sum of elementwise products in a
  fixed order, never BLAS (``@``, ``np.dot``, ``einsum`` may block, and so round, differently
  with N).

Inside a step the filters keep their per-chair vectors and matrices *batch-last*
(:func:`columns`), so that every elementwise operation runs over N contiguous numbers; their
public arrays are batch-first.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wheelchair_env.chair_summary import ChairSummary
from wheelchair_env.errors import ConfigError


def columns(M: np.ndarray) -> np.ndarray:
    """The batch-last column layout of per-chair matrices for :func:`matvec`.

    Args:
        M: (N, m, n) per-chair matrices.

    Returns:
        (n, m, N), contiguous: entry [j, r, i] is M[i, r, j] (column j of every chair's matrix
        is the (m, N) slab [j]).
    """
    return np.ascontiguousarray(np.transpose(M, (2, 1, 0)))


def matvec(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y = M x for every chair, as Σⱼ M[:, j]·x[j] summed in the order j = 0, 1, …, batch-last.

    Args:
        M: (n, m, N) per-chair matrices in the layout of :func:`columns`.
        x: (n, N) per-chair vectors (component j of every chair is the row x[j]).

    Returns:
        (m, N), a new array: y[r, i] = ((M[i, r, 0]·x[i, 0] + M[i, r, 1]·x[i, 1]) + …) in
        the matrix's own indices, whatever N.
    """
    products = M * x[:, None, :]
    y = products[0].copy()
    for j in range(1, M.shape[0]):
        y += products[j]
    return y


def as_chairs(chair) -> tuple[tuple[ChairSummary, ...], bool]:
    """The chairs a part is reset with and whether that is a batch.

    Args:
        chair: one :class:`ChairSummary` (unbatched: N = 1) or a non-empty sequence of them
            (batched, N = its length).

    Returns:
        (the chairs as a tuple, batched).

    Raises:
        ConfigError: naming ``chair`` for anything else (an empty sequence included).
    """
    if isinstance(chair, ChairSummary):
        return (chair,), False
    if isinstance(chair, Sequence) and chair and all(isinstance(c, ChairSummary)
                                                       for c in chair):
        return tuple(chair), True
    raise ConfigError("chair", chair, "a ChairSummary or a non-empty sequence of them")


def per_chair(chairs: Sequence[ChairSummary], name: str) -> np.ndarray:
    """The attribute ``name`` of every chair as a float64 array of shape (N,)."""
    return np.array([getattr(c, name) for c in chairs], dtype=float)
