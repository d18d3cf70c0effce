"""Statistics of Monte Carlo and Latin hypercube samples, reduced over the ``sample`` dim.

The estimators are the unbiased ones of the paper's eqs. (9)-(10): the sample mean and the
sample covariance with ``n - 1`` in the denominator; the standard error of the mean is
``s / sqrt(n)``. Quantiles use numpy's default (linear interpolation, type 7). All reductions
are along ``sample`` only, so time series cost memory linear in their length.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE


def _squared_units(units: str) -> str:
    return units if units in ("", "1") else f"({units})^2"


def sample_mean(ds: xr.Dataset) -> xr.Dataset:
    """Mean over samples, eq. (9).

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0, 6.0], {"units": "m"})})
    >>> float(sample_mean(ds)["x"]), sample_mean(ds)["x"].attrs["units"]
    (3.0, 'm')
    """
    return ds.mean(SAMPLE, keep_attrs=True)


def sample_std(ds: xr.Dataset) -> xr.Dataset:
    """Standard deviation over samples with ``n - 1``.

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0, 3.0])})
    >>> float(sample_std(ds)["x"])
    1.0
    """
    return ds.std(SAMPLE, ddof=1, keep_attrs=True)


def sample_var(ds: xr.Dataset) -> xr.Dataset:
    """Variance over samples with ``n - 1``; units squared."""
    out = ds.var(SAMPLE, ddof=1, keep_attrs=True)
    for name in out.data_vars:
        out[name].attrs["units"] = _squared_units(str(ds[name].attrs.get("units", "")))
    return out


def sample_cov(a: xr.DataArray, b: xr.DataArray) -> xr.DataArray:
    """Covariance of two outputs over samples with ``n - 1`` (eq. 10), broadcast over other dims.

    Examples
    --------
    >>> a = xr.DataArray([1.0, 2.0, 3.0], dims="sample")
    >>> float(sample_cov(a, 2 * a))
    2.0
    """
    n = a.sizes[SAMPLE]
    da = a - a.mean(SAMPLE)
    db = b - b.mean(SAMPLE)
    cov = xr.dot(da, db, dim=SAMPLE) / (n - 1)
    ua, ub = a.attrs.get("units", ""), b.attrs.get("units", "")
    return cov.assign_attrs(units=_squared_units(ua) if ua == ub else f"{ua} {ub}".strip())


def standard_error(ds: xr.Dataset) -> xr.Dataset:
    """Standard error of the mean, ``s / sqrt(n)``.

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0, 3.0, 4.0])})
    >>> round(float(standard_error(ds)["x"]), 6)
    0.645497
    """
    return sample_std(ds) / np.sqrt(ds.sizes[SAMPLE])


def sample_quantile(ds: xr.Dataset, q: float | Sequence[float]) -> xr.Dataset:
    """Quantiles over samples, with a ``quantile`` dim.

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0, 3.0, 4.0, 5.0])})
    >>> sample_quantile(ds, [0.5])["x"].values.tolist()
    [3.0]
    """
    return ds.quantile(np.atleast_1d(np.asarray(q, dtype=float)), dim=SAMPLE, keep_attrs=True)
