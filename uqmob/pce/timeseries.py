"""One sparse basis for a whole time series, chosen on its Karhunen-Loeve components.

Fitting a sparse PCE per time step would run one model search per step (thousands for a rover
run) and give neighbouring steps different bases. Instead:

1. The columns of ``y`` (time steps, possibly of several variables) are centred and scaled to unit
   standard deviation (columns that do not vary get weight 0), and their leading principal
   components (the empirical Karhunen-Loeve expansion, from the SVD ``Y = U S V^T``) are kept up to
   a share ``energy`` of the total variance. The scores ``Z = U S`` (``n_runs x r``, with ``r``
   typically a handful) carry everything the inputs do to the series.
2. One *simultaneous* orthogonal matching pursuit (Tropp, Gilbert & Strauss 2006) orders the
   candidate terms for all components at once: each step adds the term whose normalised column
   has the largest correlation norm ``||psi_j^T R||_2`` with the current residual ``R`` of ``Z``,
   so a term that matters for any component enters.
3. The prefix of that path with the smallest total corrected LOO error of the components (their
   LOO residual energy, :func:`uqmob.pce.sparse.best_prefix`) is the shared basis.
4. Every column of ``y`` is fitted on that basis by one least-squares solve, with the corrected
   LOO error of each column.

The cost is one SVD of ``y``, one greedy path on ``r`` columns, and one multi-column solve: close
to a single column's sparse fit, whatever the number of time steps.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular

from uqmob.pce.fit import constant_columns, relative_loo, single_blas_thread, spread_about_mean
from uqmob.pce.sparse import (
    DEPENDENT_RTOL,
    SparseFit,
    _centred_unit,
    best_prefix,
    correction_factor,
    max_path_terms,
)

#: Share of the (standardised) variance the kept components must explain.
DEFAULT_ENERGY = 0.9999
#: At most this many components steer the basis choice.
MAX_COMPONENTS = 20
#: A column whose standard deviation is below this fraction of the largest one does not vary.
STEADY_RTOL = 1e-9


def kl_scores(
    y: np.ndarray, energy: float = DEFAULT_ENERGY, max_components: int = MAX_COMPONENTS
) -> np.ndarray:
    """``(n_runs, r)`` scores of the leading principal components of the standardised columns.

    Examples
    --------
    >>> t = np.linspace(0, 1, 50)
    >>> a = np.random.default_rng(0).normal(size=(20, 2))
    >>> kl_scores(a[:, :1] * np.sin(t) + a[:, 1:] * t**2).shape  # two shapes: two components
    (20, 2)
    """
    centred = y - y.mean(axis=0)
    std = centred.std(axis=0)
    varies = std > STEADY_RTOL * max(float(std.max(initial=0.0)), 1e-300)
    if not varies.any():
        return np.zeros((y.shape[0], 0))
    scaled = centred[:, varies] / std[varies]
    # The n x n Gram matrix is cheaper than an SVD of a wide n x T block.
    eigenvalues, vectors = np.linalg.eigh(scaled @ scaled.T)
    eigenvalues, vectors = np.clip(eigenvalues[::-1], 0.0, None), vectors[:, ::-1]
    share = np.cumsum(eigenvalues) / eigenvalues.sum()
    r = min(int(np.searchsorted(share, energy) + 1), max_components, y.shape[0] - 1)
    return vectors[:, :r] * np.sqrt(eigenvalues[:r])


def simultaneous_omp_order(x: np.ndarray, z: np.ndarray, max_terms: int) -> np.ndarray:
    """Columns of ``x`` (centred, unit norm) in the order simultaneous OMP picks them for ``z``.

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> x = rng.normal(size=(50, 6))
    >>> x = (x - x.mean(0)) / np.linalg.norm(x - x.mean(0), axis=0)
    >>> z = np.column_stack([x[:, 2] + 0.1 * x[:, 5], -x[:, 2] + 2 * x[:, 0]])
    >>> simultaneous_omp_order(x, z, 3).tolist()
    [0, 2, 5]
    """
    n, p = x.shape
    steps = min(max_terms, p, n)
    basis = np.empty((n, steps))  # orthonormal directions of the chosen columns
    # X^T R, updated by a rank-one term per step instead of recomputed (r times cheaper).
    correlation = x.T @ z
    available = np.ones(p, dtype=bool)
    order: list[int] = []
    for _ in range(steps):
        strength = np.einsum("ij,ij->i", correlation, correlation)
        strength[~available] = -1.0
        j = int(np.argmax(strength))
        k = len(order)
        # Gram-Schmidt twice: stays orthogonal to round-off even after many steps.
        direction = x[:, j] - basis[:, :k] @ (basis[:, :k].T @ x[:, j])
        direction -= basis[:, :k] @ (basis[:, :k].T @ direction)
        norm = float(np.linalg.norm(direction))
        available[j] = False
        if strength[j] <= 0 or norm <= DEPENDENT_RTOL:
            break
        direction /= norm
        basis[:, k] = direction
        correlation -= np.outer(x.T @ direction, direction @ z)
        order.append(j)
    return np.asarray(order, dtype=int)


def fit_shared(psi: np.ndarray, y: np.ndarray, energy: float = DEFAULT_ENERGY) -> SparseFit:
    """Sparse fit of all columns of ``y`` on one basis chosen from their KL components.

    Parameters
    ----------
    psi
        ``(n_runs, n_candidates)`` candidate design matrix; column 0 is the constant term.
    y
        ``(n_runs, n_columns)`` outputs, e.g. one variable's time steps.
    energy
        Share of the standardised variance the steering components explain.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.uniform(-1, 1, (2, 60))
    >>> psi = np.column_stack([np.ones(60), x[0], x[1], x[0] * x[1], x[0] ** 2, x[1] ** 2])
    >>> t = np.linspace(0, 1, 200)
    >>> y = np.outer(x[0], t) + np.outer(x[0] * x[1], t**2)
    >>> fit = fit_shared(psi, y)
    >>> np.flatnonzero(fit.kept[:, 0]).tolist(), bool(fit.kept.all(axis=1).any())
    ([0, 1, 3], True)
    >>> float(np.nanmax(fit.loo_error)) < 1e-20
    True
    """
    with single_blas_thread():
        return _fit_shared(psi, y, energy)


def _fit_shared(psi: np.ndarray, y: np.ndarray, energy: float) -> SparseFit:
    n, p = psi.shape
    m = y.shape[1]
    scores = kl_scores(y, energy)
    x, norms = _centred_unit(psi)
    usable = np.flatnonzero(norms > DEPENDENT_RTOL * max(float(norms.max(initial=0.0)), 1.0))
    max_terms = min(max_path_terms(n, p), usable.size)
    order = np.zeros(0, dtype=int)
    if scores.shape[1] and max_terms > 0:
        order = usable[simultaneous_omp_order(x[:, usable], scores, max_terms)] + 1
    terms = np.concatenate([[0], order])
    k, _ = best_prefix(psi[:, terms], scores) if scores.shape[1] else (1, None)
    chosen = terms[:k]
    q, r = np.linalg.qr(psi[:, chosen])
    projections = q.T @ y
    coefficients = np.zeros((p, m))
    coefficients[chosen] = solve_triangular(r, projections)
    residual = y - q @ projections
    leverage = (q**2).sum(axis=1)
    spread = spread_about_mean(y)
    trace = float((solve_triangular(r, np.eye(k)) ** 2).sum())
    loo, _ = relative_loo(residual, leverage, spread)  # as before: an interpolated run gives inf
    loo = loo * correction_factor(n, np.array(k), np.array(trace))
    kept = np.zeros((p, m), dtype=bool)
    kept[chosen] = True
    return SparseFit(coefficients, np.where(constant_columns(y), np.nan, loo), kept)
