"""Evaluating a fitted expansion at many points, in chunks of bounded memory.

``y(xi) = Psi(xi) C`` with ``Psi`` the basis at the points and ``C`` the ``(n_terms,
n_columns)`` coefficients. A million points times a few thousand columns do not fit in memory
at once, so the functions here work block by block: :func:`iter_blocks` over points (for
reductions such as probabilities) and :func:`quantiles` over columns (a quantile needs every
point of a column).
"""

from __future__ import annotations

from collections.abc import Iterator

import numba
import numpy as np
from threadpoolctl import threadpool_limits

from uqmob.pce.basis import Basis

#: Default memory budget of one evaluated block, in bytes.
CHUNK_BYTES = 64 * 2**20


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
        psi = basis.evaluate(xi[:, start : start + rows])
        count += _count_above(psi, coefficients, thresholds)
    return count / n


@numba.njit(parallel=True, cache=True)
def _count_above(psi: np.ndarray, coefficients: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Per column, how many rows of ``psi @ coefficients`` exceed the threshold.

    Fused so that the ``(n, n_columns)`` values never exist in memory: each thread takes a
    cache-sized block of points and runs through every column.
    """
    n, n_terms = psi.shape
    n_columns = coefficients.shape[1]
    block = 2048
    n_blocks = (n + block - 1) // block
    counts = np.zeros((n_blocks, n_columns), dtype=np.int64)
    for b in numba.prange(n_blocks):
        start = b * block
        stop = min(start + block, n)
        for j in range(n_columns):
            above = 0
            for i in range(start, stop):
                value = 0.0
                for k in range(n_terms):
                    value += psi[i, k] * coefficients[k, j]
                if value > thresholds[j]:
                    above += 1
            counts[b, j] = above
    return counts.sum(axis=0)


def quantiles(
    basis: Basis, coefficients: np.ndarray, xi: np.ndarray, q: np.ndarray, chunk_bytes: int = CHUNK_BYTES
) -> np.ndarray:
    """Quantiles ``q`` of each column over the points: shape ``(len(q), n_columns)``.

    ``Psi`` is evaluated once; columns are processed in blocks so that one block of values
    stays within ``chunk_bytes``.
    """
    psi_t = basis.evaluate(xi).T.copy()  # (n_terms, n): rows of values come out contiguous
    n = xi.shape[1]
    n_columns = coefficients.shape[1]
    columns = max(1, int(chunk_bytes // (8 * n)))
    out = np.empty((len(q), n_columns))
    with _one_blas_thread():
        for start in range(0, n_columns, columns):
            sl = slice(start, min(start + columns, n_columns))
            values = coefficients[:, sl].T @ psi_t
            out[:, sl] = np.quantile(values, q, axis=1)
    return out


def _one_blas_thread() -> threadpool_limits:
    """Products with a handful of terms are memory-bound: BLAS threads only add spin-waiting."""
    return threadpool_limits(limits=1, user_api="blas")
