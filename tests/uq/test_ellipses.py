"""Confidence ellipses (paper Section III.C): geometry, coverage, and drawing."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from uqmob.ellipses import confidence_ellipses, ellipse_coefficient, ellipse_patches
from uqmob.errors import UserInputError


def test_coefficient_is_equation_12_and_the_chi_square_radius() -> None:
    p = np.array([0.39346934, 0.68, 0.9, 0.95, 0.99])
    np.testing.assert_allclose(ellipse_coefficient(p), np.sqrt(-2 * np.log(1 - p)))
    np.testing.assert_allclose(ellipse_coefficient(p) ** 2, stats.chi2.ppf(p, df=2))
    assert float(ellipse_coefficient(1 - np.exp(-0.5))) == pytest.approx(1.0)
    for bad in (0.0, 1.0, -0.1, 1.5):
        with pytest.raises(UserInputError, match=r"in \(0, 1\)"):
            ellipse_coefficient(bad)


@settings(max_examples=30, deadline=None)
@given(
    sx=st.floats(1e-3, 1e3),
    sy=st.floats(1e-3, 1e3),
    r=st.floats(-0.999, 0.999),
    p=st.floats(0.01, 0.999),
)
def test_axes_and_angle_equal_the_scaled_eigen_decomposition(
    sx: float, sy: float, r: float, p: float
) -> None:
    cov = np.array([[sx**2, r * sx * sy], [r * sx * sy, sy**2]])
    e = confidence_ellipses(1.0, -2.0, cov[0, 0], cov[1, 1], cov[0, 1], [p]).isel(probability=0)
    values, vectors = np.linalg.eigh(cov)
    c = float(ellipse_coefficient(p))
    scale = c * np.sqrt(values[1])
    assert float(e.semi_major) == pytest.approx(c * np.sqrt(values[1]), rel=1e-9)
    assert float(e.semi_minor) == pytest.approx(c * np.sqrt(values[0]), rel=1e-6, abs=1e-9 * scale)
    angle = np.radians(float(e.angle_deg))
    major = vectors[:, 1]
    # The major axis agrees with the eigenvector up to sign (a circle has no direction to check).
    if values[1] - values[0] > 1e-6 * values[1]:
        assert abs(abs(np.cos(angle) * major[0] + np.sin(angle) * major[1]) - 1) < 1e-6
    assert -90.0 < float(e.angle_deg) <= 90.0
    assert (float(e.center_x), float(e.center_y)) == (1.0, -2.0)


def _inside(points: np.ndarray, e: xr.Dataset) -> np.ndarray:
    """Points inside the ellipse, using only its centre, semi-axes and angle."""
    dx, dy = points[0] - float(e.center_x), points[1] - float(e.center_y)
    a = np.radians(float(e.angle_deg))
    u = dx * np.cos(a) + dy * np.sin(a)
    v = -dx * np.sin(a) + dy * np.cos(a)
    return (u / float(e.semi_major)) ** 2 + (v / float(e.semi_minor)) ** 2 <= 1


def test_68_and_95_percent_ellipses_of_a_gaussian_sample_hold_68_and_95_percent() -> None:
    rng = np.random.default_rng(0)
    cov = np.array([[4.0, 2.4], [2.4, 2.25]])
    points = rng.multivariate_normal([3.0, -1.0], cov, size=200_000).T
    s = np.cov(points, ddof=1)
    e = confidence_ellipses(points[0].mean(), points[1].mean(), s[0, 0], s[1, 1], s[0, 1], (0.68, 0.95))
    for p in (0.68, 0.95):
        share = _inside(points, e.sel(probability=p)).mean()
        # Binomial standard error of the share is below 0.0011; allow 4 of them.
        assert share == pytest.approx(p, abs=0.0045)


def test_vectorised_over_time_with_units_and_degenerate_steps() -> None:
    t = xr.DataArray(np.arange(4.0), dims="time")
    var = (t**2).assign_attrs(units="m^2")
    e = confidence_ellipses(
        (2 * t).assign_attrs(units="m"), t.assign_attrs(units="m"), var, 0.25 * var, 0 * t, [0.5, 0.9, 0.95]
    )
    assert e["semi_major"].dims == ("probability", "time")
    assert e["semi_major"].attrs["units"] == "m" and e["angle_deg"].attrs["units"] == "degree"
    # The deterministic first step has a point ellipse, not NaN.
    assert float(e["semi_major"].isel(time=0, probability=0)) == 0.0
    assert np.isfinite(e["angle_deg"]).all()
    np.testing.assert_allclose(
        e["semi_minor"] / e["semi_major"], np.where(t > 0, 0.5, np.nan)[None, :].repeat(3, 0)
    )


def test_patches_draw_every_ellipse() -> None:
    e = confidence_ellipses(0.0, 0.0, 9.0, 1.0, 0.0, (0.68, 0.95))
    patches = ellipse_patches(e, fill=False, edgecolor="k")
    assert len(patches) == 2
    assert patches[1].width == pytest.approx(2 * 3 * float(ellipse_coefficient(0.95)))
    assert patches[1].height == pytest.approx(2 * float(ellipse_coefficient(0.95)))
    assert patches[0].get_fill() is False
