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


# -- the uncertainty of the statistics above -------------------------------------------------------
#: Bootstrap replicates behind the 95 % intervals of quantiles and ellipse axes.
BOOTSTRAP_SAMPLES = 1000
#: Seed of the bootstrap resampling, so a report is reproducible.
BOOTSTRAP_SEED = 20_240_521
#: Coverage of every interval this module gives.
LEVEL = 0.95
#: Dim of an interval's two ends.
BOUND = "bound"


def _z(level: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(0.5 + level / 2))


def _interval(lower: xr.Dataset, upper: xr.Dataset) -> xr.Dataset:
    both = xr.concat([lower, upper], dim=BOUND, coords="minimal", compat="override")
    return both.assign_coords({BOUND: ["lower", "upper"]})


def mean_interval(ds: xr.Dataset, level: float = LEVEL) -> xr.Dataset:
    """Interval ``mean ± t s / sqrt(n)`` (Student's t with ``n - 1`` degrees of freedom), dim ``bound``.

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0, 3.0, 4.0])})
    >>> [round(v, 4) for v in mean_interval(ds)["x"].values.tolist()]
    [0.4457, 4.5543]
    """
    from scipy.stats import t

    n = ds.sizes[SAMPLE]
    half = standard_error(ds) * float(t.ppf(0.5 + level / 2, max(n - 1, 1)))
    mean = sample_mean(ds)
    return _interval(mean - half, mean + half).assign_attrs(level=level)


def std_standard_error(ds: xr.Dataset) -> xr.Dataset:
    """Standard error of the sample standard deviation, from the fourth central moment.

    ``Var(s^2) = (m4 - s^4 (n - 3) / (n - 1)) / n`` (Cramér's large-sample formula, with ``m4``
    the sample fourth central moment), and the delta method ``se(s) = se(s^2) / (2 s)``. For a
    normal output this is ``s / sqrt(2 (n - 1))`` to leading order; for a heavy-tailed one it is
    larger, which is why the fourth moment is used rather than the normal formula. Zero where
    the output does not vary.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ds = xr.Dataset({"x": ("sample", rng.normal(size=20_000))})
    >>> round(float(std_standard_error(ds)["x"] * np.sqrt(2 * 19_999)), 2)  # normal: 1/sqrt(2(n-1))
    1.0
    """
    n = ds.sizes[SAMPLE]
    centred = ds - ds.mean(SAMPLE)
    m4 = (centred**4).mean(SAMPLE)
    var = ds.var(SAMPLE, ddof=1)
    var_of_var = np.maximum((m4 - var**2 * (n - 3) / (n - 1)) / n, 0.0)
    std = np.sqrt(var)
    out = xr.where(std > 0, np.sqrt(var_of_var) / (2 * xr.where(std > 0, std, 1.0)), 0.0)
    for name in out.data_vars:
        out[name].attrs = dict(ds[name].attrs)
    return out


def std_interval(ds: xr.Dataset, level: float = LEVEL) -> xr.Dataset:
    """Interval ``s ± z se(s)`` (normal approximation, :func:`std_standard_error`), lower end >= 0."""
    s, half = sample_std(ds), std_standard_error(ds) * _z(level)
    lower = (s - half).clip(min=0.0)
    for name in lower.data_vars:
        lower[name].attrs = dict(s[name].attrs)
    return _interval(lower, s + half).assign_attrs(level=level)


def bootstrap_indices(n: int, n_boot: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """``(n_boot, n)`` resampled sample indices (with replacement), each row sorted.

    Sorted rows are what :func:`quantile_interval` needs: the ``k``-th smallest of a resample is
    the value at the ``k``-th smallest resampled rank, whatever the output.
    """
    rng = np.random.default_rng(seed)
    return np.sort(rng.integers(0, n, size=(n_boot, n)), axis=1)


def _percentile_bounds(replicates: np.ndarray, level: float) -> np.ndarray:
    """The percentile-bootstrap interval over axis 0: shape ``(2, ...)``."""
    return np.quantile(replicates, [0.5 - level / 2, 0.5 + level / 2], axis=0)


def quantile_interval(
    ds: xr.Dataset,
    q: float | Sequence[float],
    level: float = LEVEL,
    n_boot: int = BOOTSTRAP_SAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> xr.Dataset:
    """Percentile-bootstrap interval of each quantile (numpy's linear rule), dims ``bound, quantile``.

    Vectorised over every output and step at once: each output's samples are sorted once, and a
    bootstrap replicate's quantile is read from the sorted values at the resample's sorted ranks
    (:func:`bootstrap_indices`), so the cost is ``n_boot x levels x columns`` look-ups, whatever
    the run count. Every output and step sees the same resampled ranks (a fixed ``seed``), so the
    report is reproducible.

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", np.arange(101.0))})
    >>> lo, hi = quantile_interval(ds, 0.5)["x"].values.ravel().tolist()
    >>> lo < 50.0 < hi, hi - lo < 30
    (True, True)
    """
    levels = np.atleast_1d(np.asarray(q, dtype=float))
    n = ds.sizes[SAMPLE]
    ranks = bootstrap_indices(n, n_boot, seed)
    position = (n - 1) * levels
    below = np.floor(position).astype(int)
    above = np.minimum(below + 1, n - 1)
    frac = position - below
    out = {}
    for name, da in ds.data_vars.items():
        others = [d for d in da.dims if d != SAMPLE]
        values = np.sort(da.transpose(SAMPLE, *others).values.reshape(n, -1), axis=0)
        # (n_boot, levels, columns): the linear rule at each replicate's sorted ranks
        lo_values = values[ranks[:, below]]
        hi_values = values[ranks[:, above]]
        replicates = lo_values + frac[None, :, None] * (hi_values - lo_values)
        bounds = _percentile_bounds(replicates, level).reshape(2, len(levels), *(da.sizes[d] for d in others))
        out[name] = xr.DataArray(
            bounds,
            dims=(BOUND, "quantile", *others),
            coords={
                BOUND: ["lower", "upper"],
                "quantile": levels,
                **{d: da[d] for d in others if d in da.coords},
            },
            attrs=dict(da.attrs),
        )
    return xr.Dataset(out).assign_attrs(level=level, bootstrap_samples=n_boot, bootstrap_seed=seed)


def bootstrap_moments(
    a: xr.DataArray, b: xr.DataArray, n_boot: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> dict[str, xr.DataArray]:
    """Bootstrap replicates of the mean, variance (``n - 1``) and covariance of two outputs.

    Returns ``mean_a, mean_b, var_a, var_b, cov_ab`` with a leading ``replicate`` dim. Each
    replicate is a multinomial weighting of the runs, so all five come from five matrix
    products ``W @ values`` over every step at once; the outputs are centred first so the
    variances lose no precision to cancellation.
    """
    n = a.sizes[SAMPLE]
    rng = np.random.default_rng(seed)
    weights = rng.multinomial(n, np.full(n, 1.0 / n), size=n_boot) / n  # (n_boot, n), rows sum to 1
    a, b = xr.broadcast(a, b)
    others = [d for d in a.dims if d != SAMPLE]
    shape = [a.sizes[d] for d in others]
    av = a.transpose(SAMPLE, *others).values.reshape(n, -1)
    bv = b.transpose(SAMPLE, *others).values.reshape(n, -1)
    ca, cb = av.mean(axis=0), bv.mean(axis=0)
    da, db = av - ca, bv - cb
    ma, mb = weights @ da, weights @ db
    scale = n / (n - 1)
    moments = {
        "mean_a": ma + ca,
        "mean_b": mb + cb,
        "var_a": (weights @ (da * da) - ma**2) * scale,
        "var_b": (weights @ (db * db) - mb**2) * scale,
        "cov_ab": (weights @ (da * db) - ma * mb) * scale,
    }
    coords = {d: a[d] for d in others if d in a.coords}
    return {
        key: xr.DataArray(value.reshape(n_boot, *shape), dims=("replicate", *others), coords=coords)
        for key, value in moments.items()
    }


def percentile_interval(replicates: xr.Dataset, level: float = LEVEL) -> xr.Dataset:
    """The percentile-bootstrap interval of replicates along ``replicate``: dim ``bound``."""
    bounds = replicates.quantile([0.5 - level / 2, 0.5 + level / 2], dim="replicate")
    return bounds.rename(quantile=BOUND).assign_coords({BOUND: ["lower", "upper"]}).assign_attrs(level=level)
