"""Deterministic outputs: no LOO error and no Sobol indices from round-off, judged on the variable's scale."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.pce.fit import fit_ols
from uqmob.pce.sparse import fit_path, nested_loo
from uqmob.pce.timeseries import fit_shared

SPACE = ParameterSpace.from_mapping(
    {
        "a": {"distribution": "normal", "mean": 0.0, "std": 1.0},
        "b": {"distribution": "uniform", "lower": -1.0, "upper": 1.0},
    }
)
#: Least squares on the paper's design, and the sparse fits with a degree search.
FITS = {
    "ols": {},
    "lars": {"fit": "lars", "design": "sobol", "samples": 32, "order": 1, "max_order": 3},
    "omp": {"fit": "omp", "design": "sobol", "samples": 32},
}


def _design_matrix(n: int = 12) -> np.ndarray:
    x = np.random.default_rng(0).uniform(-1, 1, n)
    return np.column_stack([np.ones(n), x, x**2])


@pytest.mark.parametrize("value", [0.1, 0.3, 3.0, -7.7])
def test_every_fit_gives_nan_loo_for_a_constant_column(value: float) -> None:
    """The mean of twelve copies of 0.1 is not 0.1: the spread is round-off, not a denominator."""
    psi = _design_matrix()
    y = np.column_stack([np.full(12, value), psi[:, 1]])
    if value in (0.1, 0.3):
        assert ((y[:, 0] - y[:, 0].mean()) ** 2).sum() > 0  # the trap: a nonzero "spread"
    for loo in (
        fit_ols(psi, y).loo_error,
        fit_path(psi, y, "lars").loo_error,
        fit_path(psi, y, "omp").loo_error,
        fit_shared(psi, y).loo_error,
        nested_loo(psi, y)[-1],
    ):
        assert np.isnan(loo[0]), loo
        assert loo[1] < 1e-20  # the linear column is fitted exactly


def _outputs(design: xr.Dataset, noise: float = 1e-17) -> xr.Dataset:
    xi = SPACE.to_standard(design)
    n = design.sizes["sample"]
    t = np.linspace(0.0, 2.0, 5)
    jitter = noise * np.random.default_rng(1).normal(size=n)
    return xr.Dataset(
        {
            # zero up to float noise at t = 0, measured against the whole series' scale
            "y": (("sample", "time"), np.outer(xi[0], t) + jitter[:, None], {"units": "m"}),
            "constant": ("sample", np.full(n, 0.1), {"units": "m"}),
            # a real micrometre spread on a kilometre coordinate
            "far": ("sample", 1000.0 + 1e-6 * (xi[0] + 0.5 * xi[1]), {"units": "m"}),
        },
        coords={"time": t},
    )


@pytest.mark.parametrize("fit", FITS)
def test_noise_and_constants_are_deterministic_real_small_spreads_are_not(fit: str) -> None:
    method = make_method("pce", SPACE, **FITS[fit])
    design = method.design(0)
    result = method.analyze(design, _outputs(design))
    deterministic = result.deterministic()
    assert bool(deterministic["constant"]) and bool(deterministic["y"].isel(time=0))
    assert not deterministic["y"].isel(time=slice(1, None)).any() and not bool(deterministic["far"])
    loo, first, total = result.loo_error(), result.sobol_first(), result.sobol_total()
    for indices in (first, total):
        assert np.isnan(indices["constant"]).all() and np.isnan(indices["y"].isel(time=0)).all()
    assert np.isnan(loo["constant"]) and np.isnan(loo["y"].isel(time=0))
    # Where the output does vary, the answers are the model's, not noise.
    np.testing.assert_allclose(first["y"].isel(time=slice(1, None)).values, [[1.0] * 4, [0.0] * 4], atol=1e-9)
    assert (loo["y"].isel(time=slice(1, None)) < 1e-12).all()
    # far: 1e-6 (xi_a + xi_b / 2) with Var xi_a = 1, Var xi_b = 1/3: shares 12/13 and 1/13.
    np.testing.assert_allclose(first["far"].values, [12 / 13, 1 / 13], atol=1e-6)
    assert float(result.std()["far"]) == pytest.approx(1e-6 * np.sqrt(1 + 1 / 12), rel=1e-6)
