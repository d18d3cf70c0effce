"""Fitting PCE coefficients: one least-squares solve for every output and every time step.

All numeric outputs are flattened to the columns of one matrix ``Y`` of shape
``(n_runs, n_columns)`` (:class:`ColumnLayout`), so the design matrix ``Psi`` is factorised once
(SVD, ``Psi = U S V^T``) and ``C = V S^{-1} U^T Y`` gives every column's coefficients at once.

The leave-one-out error is analytic: with the hat matrix ``H = Psi (Psi^T Psi)^{-1} Psi^T =
U U^T``, the residual of run ``i`` when it is left out of the fit is ``e_i / (1 - h_ii)``
(Allen's PRESS), so no refit is needed. The relative LOO error of a column is
``sum_i (e_i / (1 - h_ii))^2 / sum_i (y_i - mean(y))^2``, the normalisation of UQLab and
OpenTURNS (0 is a perfect surrogate, 1 is no better than the sample mean).

``fit`` is a dispatch point: :data:`FITS` maps a name to a function ``(psi, y) -> Fit``:
``"ols"`` (here), and the sparse ``"lars"`` and ``"omp"`` of :mod:`uqmob.pce.sparse`, which
choose one basis per column (:mod:`uqmob.pce.selection` gives a time series one shared basis).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Hashable
from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np
import scipy.linalg  # noqa: F401  (loads scipy's BLAS before _thread_pools() scans for it)
import xarray as xr
from threadpoolctl import ThreadpoolController

from uqmob.contract import SAMPLE, TERM
from uqmob.errors import SimulationError, UserInputError, unknown_name_message

#: A design matrix whose condition number exceeds this cannot be trusted to give coefficients.
MAX_CONDITION = 1e12


@dataclass(frozen=True)
class ColumnLayout:
    """Where each output variable lives in the flattened column matrix, and how to rebuild it."""

    names: tuple[Hashable, ...]
    slices: tuple[slice, ...]
    templates: tuple[xr.DataArray, ...]  # one sample of each variable: dims, coords and attrs

    @classmethod
    def stack(cls, outputs: xr.Dataset, names: tuple[Hashable, ...]) -> tuple[np.ndarray, ColumnLayout]:
        """``Y`` of shape ``(n_samples, n_columns)`` and the layout to undo it."""
        blocks, slices, templates = [], [], []
        start = 0
        n = outputs.sizes[SAMPLE]
        for name in names:
            var = outputs[name].transpose(SAMPLE, ...)
            block = np.asarray(var.values, dtype=float).reshape(n, -1)
            blocks.append(block)
            slices.append(slice(start, start + block.shape[1]))
            start += block.shape[1]
            templates.append(var.isel({SAMPLE: 0}, drop=True))
        y = np.concatenate(blocks, axis=1) if blocks else np.zeros((n, 0))
        return y, cls(tuple(names), tuple(slices), tuple(templates))

    @property
    def n_columns(self) -> int:
        return self.slices[-1].stop if self.slices else 0

    def unstack(
        self, flat: np.ndarray, lead: tuple[str, np.ndarray | None] | None = None, units: str | None = None
    ) -> xr.Dataset:
        """Rebuild a Dataset from ``flat`` of shape ``(n_columns,)`` or ``(k, n_columns)``.

        ``lead`` names the leading dim of a 2-D ``flat`` (and its coordinate); ``units``, when
        given, replaces each variable's units (e.g. ``"1"`` for indices).
        """
        variables = {}
        for name, sl, template in zip(self.names, self.slices, self.templates, strict=True):
            attrs = dict(template.attrs)
            if units is not None:
                attrs["units"] = units
            if lead is None:
                data = flat[sl].reshape(template.shape)
                variables[name] = xr.DataArray(data, dims=template.dims, coords=template.coords, attrs=attrs)
            else:
                dim, coord = lead
                data = flat[:, sl].reshape((flat.shape[0], *template.shape))
                da = xr.DataArray(data, dims=(dim, *template.dims), coords=template.coords, attrs=attrs)
                if coord is not None:
                    da = da.assign_coords({dim: coord})
                variables[name] = da
        return xr.Dataset(variables)


@dataclass(frozen=True)
class Fit:
    """Coefficients ``(n_terms, n_columns)`` and relative LOO error ``(n_columns,)`` of one fit."""

    coefficients: np.ndarray
    loo_error: np.ndarray


def fit_ols(psi: np.ndarray, y: np.ndarray) -> Fit:
    """Ordinary least squares by SVD, with the analytic leave-one-out error.

    Examples
    --------
    >>> psi = np.column_stack([np.ones(5), np.arange(5.0)])
    >>> fit = fit_ols(psi, (3 + 2 * np.arange(5.0))[:, None])
    >>> np.round(fit.coefficients.ravel(), 12).tolist()
    [3.0, 2.0]
    """
    n, n_terms = psi.shape
    if n < n_terms:
        raise SimulationError(f"cannot fit {n_terms} terms from {n} successful runs: need at least {n_terms}")
    with single_blas_thread():
        return _fit_ols(psi, y)


@functools.cache
def _thread_pools() -> ThreadpoolController:
    """The BLAS libraries loaded (numpy's and scipy's; both are imported above), scanned once."""
    return ThreadpoolController()


def single_blas_thread() -> AbstractContextManager[object]:
    """Context limiting BLAS to one thread, for the small factorisations of a PCE fit.

    The design matrix is small (runs x terms): BLAS threads buy nothing, and OpenBLAS's spinning
    threads made a 100 x 20 SVD 100x slower on a loaded 2-core machine. The scan of the loaded
    libraries is done once: ``threadpool_limits`` repeats it on every call (2-3 ms, as much as a
    small sparse fit, and 20 % of a degree search whose every fit entered this context again).
    A BLAS library loaded into the process after that first scan (another package's bundled
    OpenBLAS, say) is therefore not limited.

    Examples
    --------
    >>> from threadpoolctl import threadpool_info
    >>> with single_blas_thread(), single_blas_thread():
    ...     {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}
    {1}
    """
    return _thread_pools().limit(limits=1, user_api="blas")


def _fit_ols(psi: np.ndarray, y: np.ndarray) -> Fit:
    n_terms = psi.shape[1]
    u, s, vt = np.linalg.svd(psi, full_matrices=False)
    if s[-1] <= s[0] / MAX_CONDITION:
        raise SimulationError(
            f"the design matrix of the successful runs is rank deficient (condition number "
            f"{s[0] / max(s[-1], 1e-300):.3g}): the runs left do not determine all {n_terms} terms"
        )
    coefficients = vt.T @ ((u.T @ y) / s[:, None])
    leverage = np.einsum("ij,ij->i", u, u)
    residual = y - psi @ coefficients
    loo, interpolates = relative_loo(residual, leverage, spread_about_mean(y))
    # With as many runs as terms the fit interpolates (h_ii = 1): LOO is undefined, NaN.
    loo = np.where(interpolates, np.nan, loo)
    return Fit(coefficients, np.where(constant_columns(y), np.nan, loo))


#: A run whose leverage is within this of 1 is interpolated: its leave-one-out residual is undefined.
INTERPOLATION_TOL = 1e-10


def relative_loo(
    residual: np.ndarray, leverage: np.ndarray, spread: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """The relative leave-one-out error of least-squares fits, from their residuals and leverages.

    The residual of run ``i`` when it is left out of the fit is ``e_i / (1 - h_ii)`` (no refit
    needed), so the relative LOO error is ``sum_i (e_i / (1 - h_ii))^2 / spread``: the one formula
    behind the OLS fit, the nested fits of the sparse paths and the LARS stopping rule.

    Parameters
    ----------
    residual
        ``(..., n_runs, n_columns)``: residuals of one or several fits (leading dims: the fits).
    leverage
        ``(..., n_runs)``: the diagonal of each fit's hat matrix.
    spread
        ``(n_columns,)``: ``sum_i (y_i - mean y)^2`` per column.

    Returns
    -------
    loo, interpolates
        ``(..., n_columns)`` errors (meaningless where ``interpolates``) and ``(...,)`` whether a
        fit interpolates some run (``h_ii >= 1 - 1e-10``), which each caller treats its own way.

    Examples
    --------
    >>> loo, interpolates = relative_loo(np.array([[1.0], [-1.0]]), np.array([0.5, 0.5]), np.array([8.0]))
    >>> loo.tolist(), bool(interpolates)
    ([1.0], False)
    """
    interpolates = ~np.asarray((leverage < 1 - INTERPOLATION_TOL).all(axis=-1), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        loo = ((residual / (1 - leverage)[..., None]) ** 2).sum(axis=-2) / spread
    return loo, interpolates


#: Values within this many units in the last place of a column's magnitude count as equal.
ROUNDOFF_ULPS = 8


def constant_columns(y: np.ndarray) -> np.ndarray:
    """Columns of ``y`` (runs x columns) whose values are equal up to round-off.

    Their "spread" ``sum_i (y_i - mean y)^2`` is round-off of the mean (twelve copies of 0.1
    do not average to 0.1), so a relative LOO error divided by it is garbage: it is NaN instead.
    The range is compared with a few ulps of the column's magnitude; whether a column that does
    vary is negligible next to its output variable is :func:`uqmob.pce.statistics.deterministic`.

    Examples
    --------
    >>> constant_columns(np.array([[0.1, 1.0], [0.1, 2.0], [0.1, 3.0]])).tolist()
    [True, False]
    """
    magnitude = np.abs(y).max(axis=0, initial=0.0)
    return np.ptp(y, axis=0) <= ROUNDOFF_ULPS * np.finfo(float).eps * magnitude


def spread_about_mean(y: np.ndarray) -> np.ndarray:
    """``sum_i (y_i - mean y)^2`` per column: the denominator of the relative LOO error."""
    return ((y - y.mean(axis=0)) ** 2).sum(axis=0)


def _fit_lars(psi: np.ndarray, y: np.ndarray) -> Fit:
    from uqmob.pce.sparse import fit_lars  # sparse imports Fit from here

    return fit_lars(psi, y)


def _fit_omp(psi: np.ndarray, y: np.ndarray) -> Fit:
    from uqmob.pce.sparse import fit_omp

    return fit_omp(psi, y)


#: Fitting methods by name (``Method`` setting ``fit``).
FITS: dict[str, Callable[[np.ndarray, np.ndarray], Fit]] = {
    "ols": fit_ols,
    "lars": _fit_lars,
    "omp": _fit_omp,
}


def get_fit(name: str) -> Callable[[np.ndarray, np.ndarray], Fit]:
    """The fitting function called ``name``; a :class:`~uqmob.errors.UserInputError` if unknown."""
    if name not in FITS:
        raise UserInputError(unknown_name_message("fit", name, FITS))
    return FITS[name]


def coefficient_dataset(coefficients: np.ndarray, layout: ColumnLayout, labels: list[str]) -> xr.Dataset:
    """Coefficients as a Dataset: each output with a leading ``term`` dim (label coordinate)."""
    ds = layout.unstack(coefficients, lead=(TERM, np.arange(coefficients.shape[0])))
    return ds.assign_coords(term_label=(TERM, np.asarray(labels, dtype=str)))
