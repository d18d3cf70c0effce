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

import numpy as np
import xarray as xr

from uqmob.contract import TERM

#: An output whose PCE standard deviation is below this fraction of its magnitude is deterministic.
DETERMINISTIC_RTOL = 1e-9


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


def deterministic(coefficients: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Columns whose PCE std is negligible next to ``scale`` (the outputs' largest magnitude).

    Such outputs (e.g. the fixed initial state at ``t = 0``) carry only round-off variance, whose
    Sobol indices would be noise.
    """
    return np.sqrt(variance(coefficients)) <= DETERMINISTIC_RTOL * scale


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
