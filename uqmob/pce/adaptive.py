"""Automatic degree: grow the candidate basis until the LOO error stops improving.

The candidates of degree ``q`` are the terms with ``|alpha| <= q`` (optionally hyperbolic,
``||alpha||_qnorm <= q``). Because the basis is graded, the design matrix of the largest degree is
evaluated once and every smaller degree is a subset of its columns. For ``q = min_degree,
min_degree + 1, ...`` the fit is repeated and scored by its *corrected* LOO error (a sparse fit
reports it; for plain least squares the plain LOO is multiplied by the same factor
:func:`~uqmob.pce.sparse.correction_factor`, which penalises degrees whose terms approach the
runs); the search stops when ``patience`` degrees in a row did not beat the best so far, or when
the runs cannot support a larger candidate set (plain least squares needs more runs than terms),
and the best degree wins. This is the degree-adaptive scheme of Blatman & Sudret (2011) and
UQLab.

Works on plain arrays, like :mod:`uqmob.pce.sparse`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uqmob.errors import SimulationError
from uqmob.pce.fit import Fit, single_blas_thread
from uqmob.pce.sparse import SparseFit, correction_factor, hyperbolic_mask

#: Degrees that may fail to improve the LOO error before the search stops. With 2, an odd response
#: under hyperbolic truncation stopped early: the next two degrees added only even-degree terms it
#: does not contain (8-input test, Sobol error 8e-3 instead of 9e-4).
DEFAULT_PATIENCE = 3
#: A LOO error this small is round-off: a fit that reaches it cannot be beaten by a higher degree.
ROUNDOFF_LOO = 1e-14


@dataclass(frozen=True)
class DegreeChoice:
    """The outcome of a degree search.

    Attributes
    ----------
    degree
        The chosen total degree.
    fit
        The fit at that degree, on all candidates of ``multi_indices`` (zero coefficients and
        ``kept = False`` outside the chosen degree's candidate set).
    degrees
        Degrees tried, ascending.
    loo_by_degree
        ``(len(degrees), n_columns)`` corrected LOO error of each column at each degree tried
        (what the choice was made on).
    """

    degree: int
    fit: SparseFit
    degrees: tuple[int, ...]
    loo_by_degree: np.ndarray


def score(loo: np.ndarray) -> float:
    """One number per degree: the mean LOO error over the columns that vary (NaN for none)."""
    finite = loo[np.isfinite(loo)]
    if finite.size:
        return float(finite.mean())
    return np.inf if np.isinf(loo).any() else np.nan


class DegreeSearch:
    """The stopping rule of :func:`choose_degree`, on one score per degree offered in order.

    A score improves on the best so far when it is smaller (unless the best is already at
    round-off, :data:`ROUNDOFF_LOO`, which cannot be beaten), or when it is a number and the best
    is NaN; the search has stopped once ``patience`` scores in a row did not improve. Use it to
    search degrees with another fitting code by exactly the same rule (the benchmark does this for
    OpenTURNS).

    Examples
    --------
    >>> search = DegreeSearch(patience=2)
    >>> [search.offer(value) for value in (0.5, 0.2, 0.3, 0.25)]
    [True, True, False, False]
    >>> search.best_index, search.stopped
    (1, True)
    """

    def __init__(self, patience: int = DEFAULT_PATIENCE) -> None:
        self.patience = patience
        self.best_score: float | None = None
        self.best_index = -1
        self.offered = 0
        self.misses = 0

    def offer(self, value: float) -> bool:
        """Record the next degree's score; ``True`` if it is the new best."""
        index, self.offered = self.offered, self.offered + 1
        best = self.best_score
        if best is None or (value < best and best > ROUNDOFF_LOO) or (np.isnan(best) and not np.isnan(value)):
            self.best_score, self.best_index, self.misses = value, index, 0
            return True
        self.misses += 1
        return False

    @property
    def stopped(self) -> bool:
        """``patience`` scores in a row did not improve: try no further degree."""
        return self.misses >= self.patience


def choose_degree(
    psi: np.ndarray,
    multi_indices: np.ndarray,
    y: np.ndarray,
    fit: Callable[[np.ndarray, np.ndarray], Fit],
    max_degree: int | None = None,
    q_norm: float = 1.0,
    patience: int = DEFAULT_PATIENCE,
    min_degree: int = 1,
) -> DegreeChoice:
    """Fit degrees ``min_degree..max_degree`` on the columns of ``psi`` until the corrected LOO
    error stops improving.

    Parameters
    ----------
    psi
        ``(n_runs, n_candidates)`` design matrix of the largest degree; column 0 constant.
    multi_indices
        ``(n_candidates, dimension)`` exponents of the columns, graded.
    y
        ``(n_runs, n_columns)`` outputs.
    fit
        A fitting function ``(psi, y) -> Fit``, e.g. :func:`uqmob.pce.sparse.fit_lars`.
    max_degree
        Largest degree to try (default: the largest in ``multi_indices``).
    q_norm
        Hyperbolic truncation of each degree's candidates (:func:`~uqmob.pce.sparse.hyperbolic_mask`).
    patience
        Degrees in a row without improvement before stopping.
    min_degree
        The first degree tried.

    Examples
    --------
    >>> from uqmob.pce.sparse import fit_lars
    >>> rng = np.random.default_rng(0)
    >>> x = rng.uniform(-1, 1, 60)
    >>> alpha = np.arange(9)[:, None]
    >>> psi = np.polynomial.legendre.legvander(x, 8) * np.sqrt(2 * np.arange(9) + 1)
    >>> choice = choose_degree(psi, alpha, (x**3 - x)[:, None], fit_lars)
    >>> choice.degree, choice.fit.kept[:, 0].nonzero()[0].tolist()
    (3, [0, 1, 3])
    """
    with single_blas_thread():
        return _choose_degree(psi, multi_indices, y, fit, max_degree, q_norm, patience, min_degree)


def _choose_degree(
    psi: np.ndarray,
    multi_indices: np.ndarray,
    y: np.ndarray,
    fit: Callable[[np.ndarray, np.ndarray], Fit],
    max_degree: int | None,
    q_norm: float,
    patience: int,
    min_degree: int,
) -> DegreeChoice:
    degree_of_term = np.asarray(multi_indices).sum(axis=1)
    top = int(degree_of_term.max()) if max_degree is None else int(max_degree)
    if not 0 <= min_degree <= top:
        raise ValueError(f"min_degree must be in 0..{top}, got {min_degree}")
    n_candidates, m = psi.shape[1], y.shape[1]
    degrees: list[int] = []
    losses: list[np.ndarray] = []
    search = DegreeSearch(patience)
    best: tuple[int, SparseFit] | None = None
    for degree in range(min_degree, top + 1):
        columns = np.flatnonzero(hyperbolic_mask(multi_indices, degree, q_norm) & (degree_of_term <= degree))
        try:
            result = fit(psi[:, columns], y)
        except SimulationError:
            if best is None:
                raise
            break  # the runs cannot support this many candidates
        corrected = result.loo_error if isinstance(result, SparseFit) else _corrected(psi[:, columns], result)
        degrees.append(degree)
        losses.append(corrected)
        if search.offer(score(corrected)):
            coefficients = np.zeros((n_candidates, m))
            coefficients[columns] = result.coefficients
            kept = np.zeros((n_candidates, m), dtype=bool)
            kept[columns] = result.kept if isinstance(result, SparseFit) else True
            best = (degree, SparseFit(coefficients, result.loo_error, kept))
        if search.stopped:
            break
    assert best is not None  # the first degree either fitted or raised
    return DegreeChoice(best[0], best[1], tuple(degrees), np.array(losses))


def _corrected(psi: np.ndarray, result: Fit) -> np.ndarray:
    """The plain LOO error of a least-squares fit on all of ``psi``, times Chapelle's factor."""
    s = np.linalg.svd(psi, compute_uv=False)
    factor = correction_factor(psi.shape[0], np.array(psi.shape[1]), np.array((s**-2.0).sum()))
    return result.loo_error * factor
