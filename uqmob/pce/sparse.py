"""Sparse PCE: least-angle regression and orthogonal matching pursuit, chosen by corrected LOO.

A sparse fit keeps only the terms the data support (Blatman & Sudret 2011). It works on plain
arrays: the candidate design matrix ``psi`` of shape ``(n_runs, n_candidates)`` whose first column
is the constant term, and the outputs ``y`` of shape ``(n_runs, n_columns)``.

1. A *path* orders the candidates by when they enter the model, after the constant:
   least-angle regression on the raw design (:mod:`uqmob.pce.lar`, the path OpenTURNS' ``LARS``
   follows) or orthogonal matching pursuit (:func:`sklearn.linear_model.orthogonal_mp`, on
   centred, unit-norm columns).
2. Every prefix of the path (the constant plus the first ``k`` terms) is refitted by ordinary
   least squares ("hybrid LARS"), which removes the shrinkage of the path's own coefficients.
   One QR factorisation of the ordered columns gives all prefixes at once: the prefix-``k`` fit
   is the projection on the first ``k`` columns of ``Q``, its leverages are cumulative sums of
   ``Q**2``, and ``tr((Psi_k^T Psi_k)^{-1}) = ||R_k^{-1}||_F^2`` is a cumulative sum over the
   columns of ``R^{-1}`` (the leading block of an inverse triangular matrix is the inverse of
   the leading block).
3. The prefix with the smallest *corrected* leave-one-out error is kept. The LOO residual of run
   ``i`` is ``e_i / (1 - h_ii)`` (no refit needed); the relative LOO error is
   ``sum_i (e_i / (1 - h_ii))^2 / sum_i (y_i - mean y)^2``, and the correction of Chapelle, Vapnik
   & Bengio (2002), used by Blatman & Sudret and by OpenTURNS' ``CorrectedLeaveOneOut``,
   multiplies it by

   .. math:: T(P, N) = \\frac{N}{N - P} \\left(1 + \\operatorname{tr}\\left(
      (\\Psi^T \\Psi)^{-1}\\right)\\right),

   which penalises models whose ``P`` terms approach the ``N`` runs (plain LOO is optimistic
   there, and more so after a model search).

:func:`fit_lars` and :func:`fit_omp` choose one basis per output column; for many columns (a time
series) :func:`uqmob.pce.timeseries.fit_shared` chooses one basis for all of them.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

from uqmob.pce.fit import Fit, constant_columns, relative_loo, single_blas_thread, spread_about_mean
from uqmob.pce.lar import lar_order

#: A path step whose new column is this close to the span of the earlier ones adds no information.
DEPENDENT_RTOL = 1e-10

#: The LARS path stops when the corrected LOO error of its refit exceeds this many times its
#: minimum so far. OpenTURNS stops at 2; on the Ishigami, g and lognormal benchmarks 2 lost
#: accuracy (a later, better prefix was never reached) and 5 gave the same models as no stop,
#: 15-45 % faster.
LARS_STOP_FACTOR = 5.0

#: A path orders candidate terms: ``(psi, y, max_terms) -> term indices``, the constant (column 0)
#: first, then at most ``max_terms`` others.
PathFunction = Callable[[np.ndarray, np.ndarray, int], np.ndarray]


@dataclass(frozen=True)
class SparseFit(Fit):
    """A :class:`~uqmob.pce.fit.Fit` that also says which candidate terms each column kept.

    Attributes
    ----------
    kept
        ``(n_candidates, n_columns)`` booleans; the constant term is always kept. Coefficients of
        dropped terms are exactly 0.
    """

    kept: np.ndarray


def hyperbolic_mask(multi_indices: np.ndarray, degree: int, q_norm: float = 1.0) -> np.ndarray:
    """Candidate terms of the hyperbolic truncation ``||alpha||_q <= degree``.

    ``q_norm = 1`` is the total-degree set; smaller ``q`` keeps the univariate terms of every degree
    but fewer high-order interactions (Blatman & Sudret 2011), whose variance is usually small.

    Examples
    --------
    >>> alpha = np.array([[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2]])
    >>> hyperbolic_mask(alpha, 2, q_norm=0.5).tolist()
    [True, True, True, True, False, True]
    """
    if not 0 < q_norm <= 1:
        raise ValueError(f"q_norm must be in (0, 1], got {q_norm}")
    alpha = np.asarray(multi_indices, dtype=float)
    norm = (alpha**q_norm).sum(axis=1) ** (1 / q_norm)
    # 1e-9: (1^q + 1^q)^(1/q) == 2 exactly only up to round-off.
    return norm <= degree * (1 + 1e-9)


def correction_factor(n_runs: int, n_terms: np.ndarray, trace_inverse: np.ndarray) -> np.ndarray:
    """Chapelle's ``T(P, N) = N / (N - P) (1 + tr((Psi^T Psi)^{-1}))``; ``inf`` when ``P >= N``.

    Examples
    --------
    >>> correction_factor(10, np.array([1, 5]), np.array([0.1, 0.5])).tolist()
    [1.2222222222222223, 3.0]
    """
    n_terms = np.asarray(n_terms, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(n_terms < n_runs, n_runs / (n_runs - n_terms) * (1 + trace_inverse), np.inf)


def nested_loo(psi: np.ndarray, y: np.ndarray, corrected: bool = True) -> np.ndarray:
    """Relative LOO errors of the OLS fits on every leading block ``psi[:, :k]``, ``k = 1..K``.

    Parameters
    ----------
    psi
        ``(n_runs, K)`` columns in the order they enter; ``K < n_runs``.
    y
        ``(n_runs, n_columns)`` outputs.
    corrected
        Multiply by :func:`correction_factor`.

    Returns
    -------
    ``(K, n_columns)`` relative LOO errors; ``inf`` where the block is (numerically) singular or
    interpolates, NaN for a constant column.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.uniform(-1, 1, 30)
    >>> psi = np.column_stack([np.ones(30), x, x**2])
    >>> loo = nested_loo(psi, (1 + 2 * x)[:, None] + 0.01 * rng.normal(size=(30, 1)))
    >>> int(np.argmin(loo[:, 0])) + 1  # the true model has 2 terms
    2
    """
    n, k_max = psi.shape
    if k_max >= n:
        raise ValueError(f"nested_loo needs fewer columns ({k_max}) than runs ({n})")
    q, r = np.linalg.qr(psi)
    diag = np.abs(np.diag(r))
    # A column that adds no new direction makes this prefix (and every later one) singular.
    singular = np.asarray(
        np.maximum.accumulate(diag <= DEPENDENT_RTOL * np.maximum.accumulate(diag)), dtype=bool
    )
    projections = q.T @ y  # (K, m)
    residual = y[None, :, :] - np.cumsum(q.T[:, :, None] * projections[:, None, :], axis=0)
    leverage = np.cumsum(q.T**2, axis=0)  # (K, n)
    spread = spread_about_mean(y)
    loo, interpolates = relative_loo(residual, leverage, spread)
    loo = np.where(interpolates[:, None], np.inf, loo)
    with np.errstate(divide="ignore", invalid="ignore"):
        if corrected:
            safe_r = r + np.diag(np.where(singular, 1.0, 0.0))
            r_inverse = solve_triangular(safe_r, np.eye(k_max))
            trace = np.cumsum((r_inverse**2).sum(axis=0))
            loo = loo * correction_factor(n, np.arange(1, k_max + 1), trace)[:, None]
    loo[singular] = np.inf
    return np.where(constant_columns(y), np.nan, loo)


def _centred_unit(psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-constant columns centred and scaled to unit norm, and the norms (0 for constant ones)."""
    x = psi[:, 1:] - psi[:, 1:].mean(axis=0)
    norms = np.linalg.norm(x, axis=0)
    return x / np.where(norms > 0, norms, 1.0), norms


def lars_terms(psi: np.ndarray, y: np.ndarray, max_terms: int) -> np.ndarray:
    """The constant, then up to ``max_terms`` columns of ``psi`` in least-angle regression order.

    The path of :func:`uqmob.pce.lar.lar_order` on the raw design (as OpenTURNS' ``LARS``),
    stopped once its corrected LOO error exceeds :data:`LARS_STOP_FACTOR` times its minimum.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> psi = np.column_stack([np.ones(40), rng.normal(size=(40, 5))])
    >>> lars_terms(psi, 1 + 3 * psi[:, 5] + psi[:, 2], 2).tolist()
    [0, 5, 2]
    """
    return lar_order(psi, y, max_terms + 1, first=0, stop_factor=LARS_STOP_FACTOR)


def omp_order(x: np.ndarray, z: np.ndarray, max_terms: int) -> np.ndarray:
    """Columns of ``x`` in the order orthogonal matching pursuit selects them for ``z``.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> x = rng.normal(size=(40, 5))
    >>> x = (x - x.mean(0)) / np.linalg.norm(x - x.mean(0), axis=0)
    >>> omp_order(x, 3 * x[:, 4] + x[:, 1], 2).tolist()
    [4, 1]
    """
    from sklearn.linear_model import orthogonal_mp  # 0.3-0.5 s to import: only when OMP runs

    with warnings.catch_warnings():
        # OMP stops early (with a warning) once the residual is in the span of the chosen columns.
        warnings.simplefilter("ignore", RuntimeWarning)
        path = orthogonal_mp(x, z, n_nonzero_coefs=max_terms, return_path=True)
    path = path.reshape(x.shape[1], -1)
    active = path != 0
    entered = np.where(active.any(axis=1), active.argmax(axis=1), np.iinfo(int).max)
    chosen = np.flatnonzero(active.any(axis=1))
    return chosen[np.argsort(entered[chosen], kind="stable")]


def omp_terms(psi: np.ndarray, y: np.ndarray, max_terms: int) -> np.ndarray:
    """The constant, then up to ``max_terms`` columns of ``psi`` in OMP order.

    OMP (:func:`sklearn.linear_model.orthogonal_mp`) runs on the centred, unit-norm non-constant
    columns: the constant is always in the model, and a greedy choice by correlation needs
    comparable column norms.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> psi = np.column_stack([np.ones(40), rng.normal(size=(40, 5))])
    >>> omp_terms(psi, 1 + 3 * psi[:, 5] + psi[:, 2], 2).tolist()
    [0, 5, 2]
    """
    x, norms = _centred_unit(psi)
    usable = np.flatnonzero(norms > DEPENDENT_RTOL * max(float(norms.max(initial=0.0)), 1.0))
    z = y - y.mean()
    order = np.zeros(0, dtype=int)
    if usable.size and max_terms > 0 and np.any(z != 0):
        order = usable[omp_order(x[:, usable], z, min(max_terms, usable.size))] + 1
    return np.concatenate([[0], order]).astype(int)


#: Path functions by name (``fit`` setting).
PATHS: dict[str, PathFunction] = {"lars": lars_terms, "omp": omp_terms}


def max_path_terms(n_runs: int, n_candidates: int) -> int:
    """Longest path worth scoring: every prefix must leave runs for the LOO (``P <= N - 2``)."""
    return max(min(n_candidates - 1, n_runs - 2), 0)


def best_prefix(psi_ordered: np.ndarray, y: np.ndarray) -> tuple[int, np.ndarray]:
    """Size of the prefix with the smallest total corrected LOO error over the columns of ``y``,
    and the per-column corrected LOO errors of that prefix.

    The total is ``sum_j loo_j * spread_j``, the columns' LOO residual energy, so columns weigh by
    their variance (a single column is just its own LOO error).
    """
    loo = nested_loo(psi_ordered, y)
    spread = np.where(constant_columns(y), 0.0, spread_about_mean(y))
    if not (spread > 0).any():
        return 1, loo[0]
    total = (np.nan_to_num(loo, nan=0.0, posinf=np.inf) * spread).sum(axis=1)
    k = int(np.argmin(total)) + 1
    return k, loo[k - 1]


def ols_on(psi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares coefficients of ``y`` on the full-rank columns ``psi`` (by QR)."""
    q, r = np.linalg.qr(psi)
    return solve_triangular(r, q.T @ y)


def fit_path(psi: np.ndarray, y: np.ndarray, path: str = "lars") -> SparseFit:
    """Sparse fit of every column of ``y``, each with its own basis chosen along ``path``.

    Parameters
    ----------
    psi
        ``(n_runs, n_candidates)`` candidate design matrix; column 0 is the constant term.
    y
        ``(n_runs, n_columns)`` outputs.
    path
        ``"lars"`` or ``"omp"`` (:data:`PATHS`).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.uniform(-1, 1, (2, 40))
    >>> psi = np.column_stack([np.ones(40), x[0], x[1], x[0] * x[1], x[0] ** 2])
    >>> fit = fit_path(psi, (2 + 3 * x[0] * x[1])[:, None])
    >>> fit.kept[:, 0].tolist(), np.round(fit.coefficients[:, 0], 10).tolist()
    ([True, False, False, True, False], [2.0, 0.0, 0.0, 3.0, 0.0])
    """
    with single_blas_thread():
        return _fit_path(psi, y, PATHS[path])


def _fit_path(psi: np.ndarray, y: np.ndarray, terms_of: PathFunction) -> SparseFit:
    n, p = psi.shape
    m = y.shape[1]
    coefficients = np.zeros((p, m))
    kept = np.zeros((p, m), dtype=bool)
    loo = np.full(m, np.nan)
    max_terms = max_path_terms(n, p)
    constant = constant_columns(y)
    for j in range(m):
        terms = np.zeros(1, dtype=int)
        if max_terms > 0 and not constant[j]:
            terms = terms_of(psi, y[:, j], max_terms)[: max_terms + 1]
        k, column_loo = best_prefix(psi[:, terms], y[:, j : j + 1])
        chosen = terms[:k]
        coefficients[chosen, j] = ols_on(psi[:, chosen], y[:, j])
        kept[chosen, j] = True
        loo[j] = column_loo[0]
    return SparseFit(coefficients, loo, kept)


def fit_lars(psi: np.ndarray, y: np.ndarray) -> SparseFit:
    """Hybrid LARS with corrected LOO, one basis per column (:func:`fit_path` with ``"lars"``)."""
    return fit_path(psi, y, "lars")


def fit_omp(psi: np.ndarray, y: np.ndarray) -> SparseFit:
    """OMP with corrected LOO, one basis per column (:func:`fit_path` with ``"omp"``)."""
    return fit_path(psi, y, "omp")
