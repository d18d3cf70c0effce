"""Moments and Sobol indices from the coefficients of an orthonormal expansion.

With ``y(xi) = sum_j c_j Phi_j(xi)`` and ``E[Phi_j Phi_k] = delta_jk``, ``Phi_0 = 1``:

- mean ``E[y] = c_0``;
- variance ``Var[y] = sum_{j>0} c_j^2``;
- covariance of two outputs ``Cov[y, z] = sum_{j>0} c_j^y c_j^z`` (at each time step, for the
  confidence ellipses of eqs. 9-15);
- first-order Sobol index of parameter ``i``: the share of the variance in the terms that depend
  on ``xi_i`` alone; total index: the share in every term that depends on ``xi_i``
  (Sudret 2008).

Everything is a vectorised array operation over all columns (outputs x time steps), O(T) in
the number of time steps, unlike chaospy's symbolic ``Cov`` which is O(T^2).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from uqmob.contract import TERM

#: A column whose values over the runs span at most this fraction of its output variable's
#: largest magnitude is deterministic: 1e-12 is ~4500 ulps, above round-off, and far below any
#: spread worth a Sobol index (a 1 um spread on a 1 km coordinate is 1e-9).
DETERMINISTIC_RTOL = 1e-12


def mean(coefficients: np.ndarray) -> np.ndarray:
    """``c_0`` per column.

    Examples
    --------
    >>> mean(np.array([[2.0], [3.0], [4.0]])).tolist()
    [2.0]
    """
    return coefficients[0].copy()


def variance(coefficients: np.ndarray) -> np.ndarray:
    """``sum_{j>0} c_j^2`` per column.

    Examples
    --------
    >>> variance(np.array([[2.0], [3.0], [4.0]])).tolist()
    [25.0]
    """
    return np.einsum("ij,ij->j", coefficients[1:], coefficients[1:])


def deterministic(y: np.ndarray, slices: Sequence[slice]) -> np.ndarray:
    """Columns that do not vary over the runs, next to the scale of their whole output variable.

    ``y`` is ``(n_runs, n_columns)``, ``slices`` the columns of each output variable
    (:class:`uqmob.pce.fit.ColumnLayout`). A column is deterministic when its range over the runs
    is at most :data:`DETERMINISTIC_RTOL` times its variable's scale, the largest magnitude over
    all the variable's columns (time steps, wheels). Measuring a column against its own size
    would call float noise on a zero (the fixed state at ``t = 0``) a spread, and a tiny real
    spread on a large value negligible; the variable's scale does neither. (The scale is at least
    the column's own magnitude, so the threshold is never below round-off of the column.)

    Such outputs get NaN Sobol indices and a NaN LOO error instead of ratios of round-off.

    Examples
    --------
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> y = np.outer([1.0, 2.0, 3.0], t) + np.array([[1e-17], [0.0], [-1e-17]])
    >>> deterministic(y, [slice(0, 3)]).tolist()
    [True, False, False]
    """
    spread = np.ptp(y, axis=0)
    magnitude = np.abs(y).max(axis=0, initial=0.0)
    scale = np.empty_like(magnitude)
    for sl in slices:
        scale[sl] = magnitude[sl].max(initial=0.0)
    return spread <= DETERMINISTIC_RTOL * scale


def sobol_indices(coefficients: np.ndarray, mask: np.ndarray, is_deterministic: np.ndarray) -> np.ndarray:
    """``(dimension, n_columns)`` shares of variance in the terms selected by ``mask[i]``.

    ``mask`` is :meth:`Basis.first_order_mask` or :meth:`Basis.total_order_mask`; deterministic
    columns get NaN.

    Examples
    --------
    >>> c = np.array([[1.0], [1.0], [2.0]])  # 1 + xi_b + 2 xi_a
    >>> mask = np.array([[False, False, True], [False, True, False]])
    >>> sobol_indices(c, mask, np.array([False])).ravel().tolist()
    [0.8, 0.2]
    """
    squared = coefficients**2
    var = squared[1:].sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        shares = (mask.astype(float) @ squared) / var
    shares[:, is_deterministic] = np.nan
    return shares


def covariance(coef_a: xr.DataArray, coef_b: xr.DataArray) -> xr.DataArray:
    """``sum_{j>0} c_j^a c_j^b``, broadcast over the two outputs' other dims.

    Examples
    --------
    >>> a = xr.DataArray([1.0, 2.0, 0.0], dims="term")
    >>> b = xr.DataArray([5.0, 1.0, 3.0], dims="term")
    >>> float(covariance(a, b))
    2.0
    """
    a = coef_a.isel({TERM: slice(1, None)})
    b = coef_b.isel({TERM: slice(1, None)})
    return xr.dot(a, b, dim=TERM)
