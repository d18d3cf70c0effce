"""Which terms each output keeps: one fit per output variable, at a fixed or a searched degree.

:func:`fit_expansion` turns the method settings ``fit``, ``order``, ``max_order`` and ``q_norm`` into
coefficients on one candidate basis (total degree ``max(order, max_order)``, column 0 the
constant):

- ``fit = "ols"`` at a fixed degree is one least-squares solve for every column (the paper's
  method, :func:`uqmob.pce.fit.fit_ols`); every candidate term is kept.
- ``fit = "lars"`` or ``"omp"``: an output variable with one column (a scalar) gets its own sparse
  path (:func:`uqmob.pce.sparse.fit_path`); a variable with many columns (a time series, or one
  value per wheel) gets **one** basis for all its columns, chosen on its Karhunen-Loeve
  components by simultaneous OMP (:func:`uqmob.pce.timeseries.fit_shared`), then every column is
  fitted on it in one solve. LARS has no multi-response form in scikit-learn, so the shared basis
  is chosen by simultaneous OMP under both names; the selection criterion (corrected LOO) is
  the same.
- ``max_order`` given: the degree is searched from ``order`` to ``max_order`` for each output
  variable separately (:func:`uqmob.pce.adaptive.choose_degree`), by corrected LOO.
- ``q_norm < 1`` restricts every degree's candidates to the hyperbolic set
  ``||alpha||_q <= degree`` (:func:`uqmob.pce.sparse.hyperbolic_mask`).

Works on plain arrays; :class:`uqmob.methods.PCEMethod` calls it with the stacked outputs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from uqmob.pce.adaptive import choose_degree
from uqmob.pce.fit import FITS, Fit, fit_ols
from uqmob.pce.sparse import SparseFit, hyperbolic_mask
from uqmob.pce.timeseries import fit_shared


@dataclass(frozen=True)
class ExpansionFit:
    """Coefficients on the candidate basis and what the fit chose.

    Attributes
    ----------
    coefficients
        ``(n_candidates, n_columns)``; exactly 0 for terms a column did not keep.
    loo_error
        ``(n_columns,)`` relative LOO error: corrected (Chapelle's factor) for sparse fits, plain
        for least squares; NaN for columns that do not vary or that the fit interpolates.
    kept
        ``(n_candidates, n_columns)`` booleans.
    degree
        ``(n_variables,)`` candidate degree used for each output variable.
    """

    coefficients: np.ndarray
    loo_error: np.ndarray
    kept: np.ndarray
    degree: np.ndarray


def column_fit(fit: str, n_columns: int) -> Callable[[np.ndarray, np.ndarray], Fit]:
    """The fit for one output variable of ``n_columns`` columns: shared basis if sparse and wide."""
    if fit == "ols" or n_columns == 1:
        return FITS[fit]
    return fit_shared


def candidate_columns(multi_indices: np.ndarray, degree: int, q_norm: float) -> np.ndarray:
    """Candidates of degree ``degree``: ``|alpha| <= degree`` and ``||alpha||_q <= degree``."""
    alpha = np.asarray(multi_indices)
    return hyperbolic_mask(alpha, degree, q_norm) & (alpha.sum(axis=1) <= degree)


def fit_expansion(
    psi: np.ndarray,
    multi_indices: np.ndarray,
    y: np.ndarray,
    slices: Sequence[slice],
    fit: str = "ols",
    order: int = 2,
    max_order: int | None = None,
    q_norm: float = 1.0,
) -> ExpansionFit:
    """Fit every output variable (columns ``y[:, slices[v]]``) as the settings say.

    Parameters
    ----------
    psi
        ``(n_runs, n_candidates)`` design matrix of the candidate basis, degree
        ``max(order, max_order)``, graded (column 0 the constant).
    multi_indices
        ``(n_candidates, dimension)`` exponents of the columns of ``psi``.
    y
        ``(n_runs, n_columns)`` outputs.
    slices
        The columns of each output variable (:class:`uqmob.pce.fit.ColumnLayout`).
    fit
        ``"ols"``, ``"lars"`` or ``"omp"``.
    order
        The degree (fixed), or the first degree tried when ``max_order`` is given.
    max_order
        The largest degree tried; ``None`` for a fixed degree.
    q_norm
        Hyperbolic truncation of the candidates, in ``(0, 1]``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.uniform(-1, 1, 40)
    >>> alpha = np.arange(7)[:, None]
    >>> psi = np.polynomial.legendre.legvander(x, 6) * np.sqrt(2 * np.arange(7) + 1)
    >>> y = np.column_stack([psi[:, 3], np.outer(psi[:, 1], [1.0, 2.0, 3.0])])
    >>> out = fit_expansion(psi, alpha, y, [slice(0, 1), slice(1, 4)], "omp", order=1, max_order=6)
    >>> out.degree.tolist(), out.kept[:, 0].nonzero()[0].tolist(), out.kept[:, 1].nonzero()[0].tolist()
    ([3, 1], [0, 3], [0, 1])
    """
    n_candidates, n_columns = psi.shape[1], y.shape[1]
    coefficients = np.zeros((n_candidates, n_columns))
    kept = np.zeros((n_candidates, n_columns), dtype=bool)
    loo = np.full(n_columns, np.nan)
    degree = np.full(len(slices), order, dtype=int)
    if max_order is None:
        columns = np.flatnonzero(candidate_columns(multi_indices, order, q_norm))
        if fit == "ols":
            # The paper's method: one solve for every output and step.
            result = fit_ols(psi[:, columns], y)
            coefficients[columns] = result.coefficients
            kept[columns] = True
            return ExpansionFit(coefficients, result.loo_error, kept, degree)
        for sl in slices:
            part = column_fit(fit, sl.stop - sl.start)(psi[:, columns], y[:, sl])
            coefficients[columns, sl] = part.coefficients
            kept[columns, sl] = part.kept if isinstance(part, SparseFit) else True
            loo[sl] = part.loo_error
        return ExpansionFit(coefficients, loo, kept, degree)
    for v, sl in enumerate(slices):
        choice = choose_degree(
            psi,
            multi_indices,
            y[:, sl],
            column_fit(fit, sl.stop - sl.start),
            max_degree=max_order,
            q_norm=q_norm,
            min_degree=order,
        )
        coefficients[:, sl] = choice.fit.coefficients
        kept[:, sl] = choice.fit.kept
        loo[sl] = choice.fit.loo_error
        degree[v] = choice.degree
    return ExpansionFit(coefficients, loo, kept, degree)
