"""The batch of chairs: what a controller was reset with, and the one matrix-vector product.

Every controller part works on N chairs at once, batch axis first: per-chair parameters are
arrays of shape (N,) (or (N, ...)), per-chair signals (N,) or (N, 2). One chair is the batch of
one. Chair i's numbers must not depend on N (``docs/ARCHITECTURE.md``), so:

* every operation is elementwise along the batch axis (IEEE +, −, ×, ÷ are correctly rounded
  whatever the SIMD width, so an elementwise result does not depend on the array's length);
* a matrix-vector product over the batch is :class:`PairwiseProduct` (:func:`matvec`), a sum
  of elementwise products in a fixed (pairwise) order, never BLAS (``@``, ``np.dot``,
  ``einsum`` may block, and so round, differently with N).

Inside a step the filters keep their per-chair vectors and matrices *batch-last*
(:func:`columns`), so that every elementwise operation runs over N contiguous numbers; their
public arrays are batch-first.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wheelchair_core.chair_summary import ChairSummary
from wheelchair_core.errors import ConfigError


def columns(M: np.ndarray, width: int | None = None) -> np.ndarray:
    """The batch-last column layout of per-chair matrices for :class:`PairwiseProduct`.

    Args:
        M: (N, m, n) per-chair matrices.
        width: the number of columns to lay out, ≥ n (default n); columns n, …, width − 1
            are zero (the padding the pairwise sum wants, a power of two).

    Returns:
        (width, m, N), contiguous: entry [j, r, i] is M[i, r, j] (column j of every chair's
        matrix is the (m, N) slab [j]).
    """
    n = M.shape[2]
    out = np.zeros((n if width is None else width, M.shape[1], M.shape[0]))
    out[:n] = np.transpose(M, (2, 1, 0))
    return out


def pairwise_width(n: int) -> int:
    """The smallest power of two ≥ n: the column count :class:`PairwiseProduct` sums."""
    return 1 << max(n - 1, 0).bit_length()


class PairwiseProduct:
    """y = M x for every chair, Σⱼ M[:, j]·x[j] summed as a fixed pairwise tree, batch-last.

    With n = 2ᵏ columns the products are summed in halves, the first half plus the second,
    k times: for n = 4, y = (p₀ + p₂) + (p₁ + p₃). The order is that of the column indices
    alone, so chair i's y does not depend on N (every step is an elementwise +); zero columns
    (the padding of :func:`columns`) add exact zeros. The products and the partial sums are
    kept in arrays made once, for matrices of one shape.

    Args:
        shape: (n, m, N) of the matrices, n a power of two.
    """

    def __init__(self, shape: tuple[int, int, int]) -> None:
        n, m, N = shape
        if n & (n - 1) or n < 1:
            raise ValueError(f"PairwiseProduct needs a power-of-two column count, not {n}")
        self._products = level = np.empty(shape)
        self._levels = []  # (first half, second half, their sum)
        half = n >> 1
        while half > 1:
            total = np.empty((half, m, N))
            self._levels.append((level[:half], level[half:], total))
            level, half = total, half >> 1
        self._last = level

    def __call__(self, M: np.ndarray, x: np.ndarray) -> np.ndarray:
        """y (m, N), a new array, of M (n, m, N) (layout of :func:`columns`) and x (n, N)
        (component j of every chair is the row x[j])."""
        products = np.multiply(M, x[:, None, :], out=self._products)
        for first, second, total in self._levels:
            np.add(first, second, out=total)
        last = self._last
        return last[0] + last[1] if len(last) > 1 else products[0].copy()


def matvec(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y = M x (m, N), a new array, by :class:`PairwiseProduct` (M (n, m, N) in the layout of
    :func:`columns`, n a power of two; x (n, N))."""
    return PairwiseProduct(M.shape)(M, x)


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
