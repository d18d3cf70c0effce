"""The least-angle regression path (Efron, Hastie, Johnstone & Tibshirani 2004) of a PCE design.

LAR adds one term at a time: the one most correlated with the current residual, then moves the
fit along the direction equiangular to every active term until another term is as correlated.
Only the *order* in which terms enter is used here; :mod:`uqmob.pce.sparse` refits every prefix by
least squares and keeps the one with the smallest corrected leave-one-out error ("hybrid LARS",
Blatman & Sudret 2011).

As in OpenTURNS' ``LARS``, the path runs on the raw design matrix of the orthonormal basis (no
centring, no column scaling: the columns already have unit mean square in expectation, and the
correlation ``psi_j^T r`` estimates the coefficient of term ``j``), with the constant entered
first. With the same designs the selected models are identical to OpenTURNS' (checked on the
Ishigami function at 100 runs, degrees 6-14). scikit-learn's ``lars_path`` gave different,
less accurate paths on the near-collinear high-degree designs of a PCE (its degenerate-step
handling), and is not used.

The inverse Cholesky factor of the active terms' Gram matrix is updated by one row per step, so
a path of ``k`` steps over ``P`` candidates and ``N`` runs costs ``O(k (N P + N k + k^2))``.
"""

from __future__ import annotations

import numpy as np

from uqmob.pce.fit import relative_loo

#: A candidate whose part orthogonal to the active terms is below this fraction of its norm is
#: (numerically) in their span and never enters.
DEPENDENT_RTOL = 1e-10


def lar_order(
    psi: np.ndarray, y: np.ndarray, max_terms: int, first: int | None = 0, stop_factor: float | None = None
) -> np.ndarray:
    """Columns of ``psi`` in the order least-angle regression activates them for ``y``.

    Parameters
    ----------
    psi
        ``(n_runs, n_candidates)`` design matrix.
    y
        ``(n_runs,)`` output.
    max_terms
        Longest path (including ``first``).
    first
        A column that enters first whatever its correlation (the constant), or ``None``.
    stop_factor
        Stop the path once the corrected LOO error of the least-squares refit of the active terms
        exceeds ``stop_factor`` times the smallest one so far (OpenTURNS stops at 2): later
        prefixes are almost never chosen, and the path is the cost. ``None`` runs it to the end.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> psi = np.column_stack([np.ones(40), rng.normal(size=(40, 5))])
    >>> lar_order(psi, 2 + 3 * psi[:, 5] + psi[:, 2], 3).tolist()
    [0, 5, 2]
    """
    n, p = psi.shape
    k_max = min(int(max_terms), p, n)
    norms = np.einsum("ij,ij->j", psi, psi)
    available = norms > 0
    # The inverse of the lower Cholesky factor of the active Gram matrix, grown by one row per
    # step: every solve becomes a product (scipy's triangular solves cost more in call overhead
    # than in arithmetic at these sizes).
    inverse = np.zeros((k_max, k_max))
    active_columns = np.empty((n, k_max))
    active: list[int] = []
    mu = np.zeros(n)
    scale = float(np.abs(y).max(initial=0.0))
    # The refit of the active terms, for the stopping rule: orthonormal columns q_k of their span
    # give the residual, the leverages and tr(G^-1) = ||L^-1||_F^2 step by step.
    residual, leverage, trace = y.astype(float).copy(), np.zeros(n), 0.0
    spread = float(((y - y.mean()) ** 2).sum())
    best_loo = np.inf
    while len(active) < k_max and available.any():
        k = len(active)
        correlation = psi.T @ (y - mu)
        if not active and first is not None:
            j = int(first)
        else:
            j = int(np.argmax(np.where(available, np.abs(correlation), -1.0)))
        c_max = abs(float(correlation[j]))
        if c_max <= 1e-14 * max(scale, 1e-300) * np.sqrt(n * norms[j]):
            break  # the residual is (numerically) zero: nothing left to explain
        available[j] = False
        row = inverse[:k, :k] @ (active_columns[:, :k].T @ psi[:, j])
        pivot = norms[j] - row @ row
        if pivot <= (DEPENDENT_RTOL**2) * norms[j]:
            continue  # in the span of the active terms
        d = np.sqrt(pivot)
        inverse[k, :k] = -(row @ inverse[:k, :k]) / d
        inverse[k, k] = 1.0 / d
        active_columns[:, k] = psi[:, j]
        active.append(j)
        if stop_factor is not None and spread > 0:
            q = active_columns[:, : k + 1] @ inverse[k, : k + 1]
            residual -= q * (q @ y)
            leverage += q**2
            trace += float(inverse[k, : k + 1] @ inverse[k, : k + 1])
            loo = _corrected_loo(residual, leverage, k + 1, trace, spread)
            best_loo = min(best_loo, loo)
            if loo > stop_factor * best_loo:
                break
        l_inv = inverse[: k + 1, : k + 1]
        signs = np.sign(correlation[active])
        signs[signs == 0] = 1.0
        gram_inv_signs = l_inv.T @ (l_inv @ signs)
        a_norm = 1.0 / np.sqrt(float(signs @ gram_inv_signs))
        u = active_columns[:, : k + 1] @ (a_norm * gram_inv_signs)  # the equiangular direction
        a = psi.T @ u
        step = c_max / a_norm
        c, e = correlation[available], a[available]
        with np.errstate(divide="ignore", invalid="ignore"):
            candidates = np.concatenate([(c_max - c) / (a_norm - e), (c_max + c) / (a_norm + e)])
        positive = candidates[candidates > 0]
        if positive.size:
            step = min(step, float(positive.min()))
        mu = mu + step * u
    return np.asarray(active, dtype=int)


def _corrected_loo(
    residual: np.ndarray, leverage: np.ndarray, n_terms: int, trace: float, spread: float
) -> float:
    """Relative LOO error (:func:`uqmob.pce.fit.relative_loo`) times Chapelle's factor (as
    :func:`uqmob.pce.sparse.nested_loo`)."""
    n = residual.size
    loo, interpolates = relative_loo(residual[:, None], leverage, spread)
    if n_terms >= n or interpolates:
        return np.inf
    return float(loo[0]) * n / (n - n_terms) * (1 + trace)
