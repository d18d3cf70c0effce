"""Confidence ellipses of a 2-D position, exactly as the paper's Section III.C.

Given the mean ``(x̄, ȳ)`` (eq. 9) and the covariance matrix ``S = [[s_x^2, s_xy], [s_xy,
s_y^2]]`` (eq. 10) of the position at one time step, the ellipse ``(x - x̄)^T S^{-1} (x - x̄) =
C^2`` (eq. 11) with

- ``C = sqrt(-2 ln(1 - P))`` (eq. 12), the radius that holds probability ``P`` of a bivariate
  normal (the chi-square quantile with 2 degrees of freedom, ``C^2 = chi2.ppf(P, 2)``);
- semi-axes ``a = C s'_x``, ``b = C s'_y`` (eq. 14) with
  ``s'^2 = [s_x^2 + s_y^2 ± sqrt((s_x^2 - s_y^2)^2 + 4 s_xy^2)] / 2`` (eq. 15), the eigenvalues
  of ``S``;
- inclination of the major axis to the x axis ``alpha = atan2(2 s_xy, s_x^2 - s_y^2) / 2``, the
  direction of the eigenvector of the larger eigenvalue, in (-90°, 90°].

The moments can come from samples (Monte Carlo, LHS) or from PCE coefficients; every function
is vectorised over any dims (time, ...).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from uqmob.errors import UserInputError

PROBABILITY = "probability"


def ellipse_coefficient(p: float | np.ndarray) -> np.ndarray:
    """``C = sqrt(-2 ln(1 - P))``, eq. (12).

    Examples
    --------
    >>> round(float(ellipse_coefficient(0.95)), 4)
    2.4477
    """
    p = np.asarray(p, dtype=float)
    if np.any(~((p > 0) & (p < 1))):
        raise UserInputError(f"ellipse probabilities must be in (0, 1), got {p.tolist()}")
    return np.sqrt(-2.0 * np.log1p(-p))


def _probabilities(probabilities: float | Sequence[float]) -> np.ndarray:
    values = np.atleast_1d(np.asarray(probabilities, dtype=float))
    ellipse_coefficient(values)
    return values


def confidence_ellipses(
    mean_x: Any,
    mean_y: Any,
    var_x: Any,
    var_y: Any,
    cov_xy: Any,
    probabilities: float | Sequence[float] = (0.68, 0.95),
) -> xr.Dataset:
    """Ellipses for every probability and every element of the (broadcast) moments.

    Parameters
    ----------
    mean_x, mean_y, var_x, var_y, cov_xy
        Moments as DataArrays (any dims, broadcast together) or arrays/scalars.
    probabilities
        Probabilities ``P`` in (0, 1).

    Returns
    -------
    xarray.Dataset
        Dims ``probability`` plus the moments' dims; variables ``center_x``, ``center_y``,
        ``semi_major``, ``semi_minor``, ``angle_deg`` and ``coefficient`` (``C``).

    Examples
    --------
    >>> e = confidence_ellipses(0.0, 0.0, 4.0, 1.0, 0.0, probabilities=[0.95])
    >>> round(float(e.semi_major[0]), 4), round(float(e.semi_minor[0]), 4), float(e.angle_deg)
    (4.8955, 2.4477, 0.0)
    """
    p = _probabilities(probabilities)
    moments = [
        m if isinstance(m, xr.DataArray) else xr.DataArray(m) for m in (mean_x, mean_y, var_x, var_y, cov_xy)
    ]
    mx, my, vx, vy, cxy = xr.broadcast(*moments)
    half_sum = (vx + vy) / 2
    half_root = np.sqrt(((vx - vy) / 2) ** 2 + cxy**2)
    s_major = np.sqrt(half_sum + half_root)
    # Round-off can make the smaller eigenvalue of a (near) singular S slightly negative.
    s_minor = np.sqrt(np.maximum(half_sum - half_root, 0.0))
    angle = np.degrees(0.5 * np.arctan2(2 * cxy, vx - vy))
    # Report -90 as +90: the same axis, one convention.
    angle = xr.where(angle <= -90.0, angle + 180.0, angle)
    c = xr.DataArray(ellipse_coefficient(p), dims=PROBABILITY, coords={PROBABILITY: p})
    units = mean_x.attrs.get("units", "") if isinstance(mean_x, xr.DataArray) else ""
    units_y = mean_y.attrs.get("units", "") if isinstance(mean_y, xr.DataArray) else ""
    axis_units = units if units == units_y else ""
    ds = xr.Dataset(
        {
            "center_x": mx.drop_attrs().assign_attrs(units=units, long_name="ellipse centre x (mean, eq. 9)"),
            "center_y": my.drop_attrs().assign_attrs(
                units=units_y, long_name="ellipse centre y (mean, eq. 9)"
            ),
            "semi_major": (c * s_major).assign_attrs(units=axis_units, long_name="major semi-axis (eq. 14)"),
            "semi_minor": (c * s_minor).assign_attrs(units=axis_units, long_name="minor semi-axis (eq. 14)"),
            "angle_deg": angle.drop_attrs().assign_attrs(
                units="degree", long_name="inclination of the major axis to the x axis"
            ),
            "coefficient": c.assign_attrs(units="1", long_name="C = sqrt(-2 ln(1 - P)) (eq. 12)"),
        }
    )
    return ds.transpose(PROBABILITY, ...)


def ellipse_patches(ds: xr.Dataset, **patch_kwargs: Any) -> list[Any]:
    """One :class:`matplotlib.patches.Ellipse` per element of ``ds`` (all dims flattened).

    Select first (e.g. ``ds.sel(probability=0.95).isel(time=slice(None, None, 10))``) to draw
    a subset; ``patch_kwargs`` go to every patch (``fill=False``, ``edgecolor=...``).

    Examples
    --------
    >>> e = confidence_ellipses(1.0, 2.0, 4.0, 1.0, 0.0, probabilities=[0.5, 0.95])
    >>> patches = ellipse_patches(e, fill=False)
    >>> len(patches), patches[0].center, round(patches[1].width, 3)
    (2, (1.0, 2.0), 9.791)
    """
    from matplotlib.patches import Ellipse

    names = ("center_x", "center_y", "semi_major", "semi_minor", "angle_deg")
    arrays = xr.broadcast(*(ds[name] for name in names))
    flat = {name: a.transpose(*arrays[2].dims).values.ravel() for name, a in zip(names, arrays, strict=True)}
    return [
        Ellipse(
            (float(cx), float(cy)),
            width=2 * float(a),
            height=2 * float(b),
            angle=float(ang),
            **patch_kwargs,
        )
        for cx, cy, a, b, ang in zip(
            flat["center_x"],
            flat["center_y"],
            flat["semi_major"],
            flat["semi_minor"],
            flat["angle_deg"],
            strict=True,
        )
    ]


def ellipse_intervals(estimate: xr.Dataset, replicates: xr.Dataset, level: float = 0.95) -> xr.Dataset:
    """Percentile-bootstrap intervals of every ellipse variable, dim ``bound`` (``lower``, ``upper``).

    Parameters
    ----------
    estimate
        :func:`confidence_ellipses` of the runs.
    replicates
        :func:`confidence_ellipses` of bootstrap replicates of the moments, with a leading
        ``replicate`` dim (see :func:`uqmob.sample_statistics.bootstrap_moments`).
    level
        Coverage of the intervals.

    The inclination is an axis, defined modulo 180°: its replicates are taken as offsets from the
    estimate wrapped into [-90°, 90°), so an ellipse near vertical does not get an interval
    spanning every angle because some replicates read -89° and others 89°.

    Examples
    --------
    >>> var_x = xr.DataArray([3.6, 4.0, 4.4], dims="replicate")
    >>> reps = confidence_ellipses(0.0, 0.0, var_x, 1.0, 0.0, [0.95])
    >>> est = confidence_ellipses(0.0, 0.0, 4.0, 1.0, 0.0, [0.95])
    >>> iv = ellipse_intervals(est, reps, level=0.5)  # quartiles of 2.4477 x (1.897, 2, 2.098)
    >>> [round(v, 3) for v in iv.semi_major.values.ravel().tolist()]
    [4.77, 5.015]
    """
    half = level / 2
    wrapped = (replicates["angle_deg"] - estimate["angle_deg"] + 90.0) % 180.0 - 90.0
    variables = {}
    for name in ("center_x", "center_y", "semi_major", "semi_minor", "angle_deg"):
        values = wrapped if name == "angle_deg" else replicates[name]
        bounds = values.quantile([0.5 - half, 0.5 + half], dim="replicate").rename(quantile="bound")
        if name == "angle_deg":
            bounds = bounds + estimate["angle_deg"]
        variables[name] = bounds.assign_attrs(estimate[name].attrs)
    out = xr.Dataset(variables).assign_coords(bound=["lower", "upper"])
    return out.transpose("bound", PROBABILITY, ...).assign_attrs(level=level)
