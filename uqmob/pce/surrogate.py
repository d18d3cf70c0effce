"""Evaluating a fitted expansion at many points, in chunks of bounded memory.

``y(xi) = Psi(xi) C`` with ``Psi`` the basis at the points and ``C`` the ``(n_terms,
n_columns)`` coefficients. A million points times a few thousand columns do not fit in memory
at once, so the functions here work block by block: :func:`iter_blocks` over points (for
reductions such as probabilities) and :func:`quantiles` over columns (a quantile needs every
point of a column).

Probabilities use a numba kernel that never holds the ``(n_points, n_columns)`` values: with
a handful of terms a matrix product is memory-bound (it writes every value out and reads it
back), while the kernel keeps one point's values for a tile of columns in cache, with the
points outside and the columns inside, so the inner loop is a SIMD multiply-add over contiguous
coefficients, two terms per pass (3x faster than the point-inside loop it replaced, and than a
BLAS product per chunk of points, measured on 10^6 points x 600 columns x 6 terms).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import AbstractContextManager

import numba
import numpy as np

from uqmob.pce.basis import Basis
from uqmob.pce.fit import single_blas_thread

#: Default memory budget of one evaluated block, in bytes.
CHUNK_BYTES = 64 * 2**20
#: Points per parallel task of :func:`_count_above`.
_POINT_BLOCK = 4096
#: Columns evaluated together for one point: their coefficients (``n_terms x 512`` doubles) stay in cache.
_COLUMN_TILE = 512


def iter_blocks(
    basis: Basis, coefficients: np.ndarray, xi: np.ndarray, chunk_bytes: int = CHUNK_BYTES
) -> Iterator[tuple[slice, np.ndarray]]:
    """Yield ``(points slice, values of shape (m, n_columns))`` over chunks of the points ``xi``.

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "normal", "mean": 0, "std": 1}})
    >>> c = np.array([[1.0], [2.0]])  # 1 + 2 xi
    >>> [v.ravel().tolist() for _, v in iter_blocks(Basis(space, 1), c, np.array([[0.0, 1.0, 2.0]]), 16)]
    [[1.0], [3.0], [5.0]]
    """
    n = xi.shape[1]
    n_columns = coefficients.shape[1]
    rows = max(1, int(chunk_bytes // (8 * max(n_columns, basis.n_terms))))
    for start in range(0, n, rows):
        sl = slice(start, min(start + rows, n))
        with _one_blas_thread():
            block = basis.evaluate(xi[:, sl]) @ coefficients
        yield sl, block


def evaluate(
    basis: Basis, coefficients: np.ndarray, xi: np.ndarray, chunk_bytes: int = CHUNK_BYTES
) -> np.ndarray:
    """All values, shape ``(n_points, n_columns)`` (the caller owns that memory)."""
    out = np.empty((xi.shape[1], coefficients.shape[1]))
    for sl, block in iter_blocks(basis, coefficients, xi, chunk_bytes):
        out[sl] = block
    return out


def exceedance(
    basis: Basis,
    coefficients: np.ndarray,
    xi: np.ndarray,
    threshold: np.ndarray,
    chunk_bytes: int = CHUNK_BYTES,
) -> np.ndarray:
    """Fraction of the points where each column exceeds ``threshold`` (scalar or per column).

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "normal", "mean": 0, "std": 1}})
    >>> xi = np.array([[-1.0, 0.0, 1.0, 2.0]])
    >>> exceedance(Basis(space, 1), np.array([[0.0], [1.0]]), xi, np.array(0.5)).tolist()
    [0.5]
    """
    n = xi.shape[1]
    thresholds = np.broadcast_to(np.asarray(threshold, dtype=float), (coefficients.shape[1],)).copy()
    coefficients = np.ascontiguousarray(coefficients, dtype=float)
    rows = max(1, int(chunk_bytes // (8 * basis.n_terms)))
    count = np.zeros(coefficients.shape[1], dtype=np.int64)
    for start in range(0, n, rows):
        psi = np.ascontiguousarray(basis.evaluate(xi[:, start : start + rows]))
        count += _count_above(psi, coefficients, thresholds)
    return count / n


@numba.njit(parallel=True, cache=True)
def _count_above(psi: np.ndarray, coefficients: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Per column, how many rows of ``psi @ coefficients`` exceed the threshold.

    Each thread takes a block of points; for each point it builds the values of a tile of
    columns term by term (a SIMD multiply-add over a contiguous copy of the tile's coefficient
    rows) and counts.
    """
    n, n_terms = psi.shape
    n_columns = coefficients.shape[1]
    n_blocks = (n + _POINT_BLOCK - 1) // _POINT_BLOCK
    counts = np.zeros((n_blocks, n_columns), dtype=np.int64)
    for b in numba.prange(n_blocks):
        start = b * _POINT_BLOCK
        stop = min(start + _POINT_BLOCK, n)
        for tile in range(0, n_columns, _COLUMN_TILE):
            width = min(_COLUMN_TILE, n_columns - tile)
            c = np.ascontiguousarray(coefficients[:, tile : tile + width])
            threshold = thresholds[tile : tile + width].copy()
            count = np.zeros(width, dtype=np.int64)
            values = np.empty(width)
            for i in range(start, stop):
                # Two terms per pass over the values: half the loads and stores (25 % faster).
                first = 2 - n_terms % 2
                p = psi[i, 0]
                q = psi[i, 1] if first == 2 else 0.0
                for j in range(width):
                    values[j] = p * c[0, j] + q * c[first - 1, j]
                for k in range(first, n_terms, 2):
                    p, q = psi[i, k], psi[i, k + 1]
                    for j in range(width):
                        values[j] += p * c[k, j] + q * c[k + 1, j]
                for j in range(width):
                    count[j] += values[j] > threshold[j]
            counts[b, tile : tile + width] = count
    return counts.sum(axis=0)


def quantiles(
    basis: Basis, coefficients: np.ndarray, xi: np.ndarray, q: np.ndarray, chunk_bytes: int = CHUNK_BYTES
) -> np.ndarray:
    """Quantiles ``q`` of each column over the points: shape ``(len(q), n_columns)``.

    The empirical quantiles of the surrogate values with numpy's default ``"linear"`` rule (equal
    to ``numpy.quantile`` of the evaluated values to round-off), found by one
    ``numpy.partition`` at the few order statistics they need rather than ``numpy.quantile``'s
    general path (half the time). ``Psi`` is evaluated once; columns are processed in blocks so
    that one block of values stays within ``chunk_bytes``.

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0, "upper": 1}})
    >>> xi = np.linspace(-1, 1, 5)[None, :]
    >>> c = np.array([[0.0], [1 / np.sqrt(3)]])  # the orthonormal Legendre P1 is sqrt(3) xi: y = xi
    >>> np.round(quantiles(Basis(space, 1), c, xi, np.array([0.5, 0.875])), 12).ravel().tolist()
    [0.0, 0.75]
    """
    levels = np.asarray(q, dtype=float)
    n = xi.shape[1]
    position = (n - 1) * levels
    low = np.floor(position).astype(np.int64)
    high = np.minimum(low + 1, n - 1)
    kth = np.unique(np.concatenate([low, high]))
    at_low, at_high = np.searchsorted(kth, low), np.searchsorted(kth, high)
    fraction = (position - low)[:, None]
    psi_t = basis.evaluate(xi).T.copy()  # (n_terms, n): rows of values come out contiguous
    n_columns = coefficients.shape[1]
    columns = max(1, int(chunk_bytes // (8 * n)))
    out = np.empty((len(levels), n_columns))
    with _one_blas_thread():
        for start in range(0, n_columns, columns):
            sl = slice(start, min(start + columns, n_columns))
            ordered = np.partition(coefficients[:, sl].T @ psi_t, kth, axis=1)[:, kth].T
            lower, upper = ordered[at_low], ordered[at_high]
            # numpy's lerp, from the nearer end: monotone and exact at both ends.
            out[:, sl] = np.where(
                fraction >= 0.5, upper - (upper - lower) * (1 - fraction), lower + (upper - lower) * fraction
            )
    return out


def _one_blas_thread() -> AbstractContextManager[object]:
    """Products with a handful of terms are memory-bound: BLAS threads only add spin-waiting."""
    return single_blas_thread()
