"""Kriging: interpolation and predictive band on a smooth 1-D function, Ishigami moments at 200
runs, a time series through its principal components, and the study's summary.json."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from toolbox_cases import ishigami_outputs, ishigami_space

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.runner import run_study
from uqmob.study import parse_study
from uqmob_analytic.functions import ishigami_statistics

SPACE_1D = ParameterSpace.from_mapping({"x": {"distribution": "uniform", "lower": 0.0, "upper": 2.0}})


def smooth(x):
    return np.sin(3 * x) + 0.5 * x


def _fit_1d(n: int, **settings):
    method = make_method("kriging", SPACE_1D, samples=n, **settings)
    design = method.design(seed=3)
    y = xr.DataArray(smooth(design["x"].values), dims="sample", attrs={"units": "m"})
    return design, method.analyze(design, xr.Dataset({"y": y}))


@pytest.mark.parametrize("kernel", ["matern-5/2", "squared-exponential"])
def test_interpolates_its_runs_and_the_95_band_covers_the_truth(kernel):
    design, result = _fit_1d(9, kernel=kernel, restarts=2)
    at_runs = result.surrogate(design)["y"].values
    np.testing.assert_allclose(at_runs, smooth(design["x"].values), atol=1e-6)
    assert result.predictive_std(design)["y"].max() < 1e-3
    test = xr.Dataset({"x": ("sample", np.linspace(0.0, 2.0, 201))})
    mean, sd = result.surrogate(test)["y"].values, result.predictive_std(test)["y"].values
    inside = np.abs(mean - smooth(test["x"].values)) <= 1.96 * sd + 1e-9
    assert inside.mean() >= 0.9, inside.mean()
    assert np.abs(mean - smooth(test["x"].values)).max() < 0.1  # and the predictor is close


def test_ishigami_moments_at_200_runs_within_2_percent():
    exact = ishigami_statistics()
    method = make_method("kriging", ishigami_space(), samples=200, kernel="squared-exponential")
    design = method.design(seed=0)
    result = method.analyze(design, ishigami_outputs(design))
    assert float(result.mean()["y"]) == pytest.approx(exact.mean, rel=0.02)
    assert float(result.std()["y"]) == pytest.approx(exact.std, rel=0.02)
    np.testing.assert_allclose(result.sobol_total()["y"].values, exact.total, atol=0.05)
    np.testing.assert_allclose(result.sobol_first()["y"].values, exact.first, atol=0.05)
    assert 0 < float(result.loo_error()["y"]) < 0.05
    # the predictive std averaged over the inputs is small next to the output's std
    assert 0 < float(result.mean_predictive_std()["y"]) < 0.2 * exact.std


def test_time_series_through_principal_components():
    space = ParameterSpace.from_mapping(
        {
            "a": {"distribution": "normal", "mean": 1.0, "std": 0.2},
            "b": {"distribution": "uniform", "lower": 0.0, "upper": 1.0},
        }
    )
    method = make_method("kriging", space, samples=40, restarts=0)
    design = method.design(seed=1)
    t = xr.DataArray(np.linspace(0.0, 1.0, 50), dims="time", name="time")
    x = (design["a"] * t + design["b"] * t**2).assign_attrs(units="m")
    y = (2 * x + design["b"]).assign_attrs(units="m")
    result = method.analyze(design, xr.Dataset({"x": x, "y": y}))
    assert [b.n_components for b in result.bases] == [2, 2]  # a t and b (t^2 or 2 t^2 + 1)
    # exact: E x = t + t^2 / 2, Var x = 0.04 t^2 + t^4 / 12
    mean, var = result.mean()["x"].values, result.var()["x"].values
    tt = t.values
    np.testing.assert_allclose(mean, tt + tt**2 / 2, atol=2e-3)
    np.testing.assert_allclose(var, 0.04 * tt**2 + tt**4 / 12, atol=2e-3)
    cov = result.cov("x", "y").values  # Cov(x, 2x + b) = 2 Var x + Cov(x, b) = 2 Var x + t^2 / 12
    np.testing.assert_allclose(cov, 2 * (0.04 * tt**2 + tt**4 / 12) + tt**2 / 12, atol=5e-3)
    np.testing.assert_allclose(result.cov("x", "x").values, var, rtol=1e-10, atol=1e-14)
    assert result.ellipses("x", "y").sizes["time"] == 50
    loo = result.loo_error()["x"].values
    assert np.isnan(loo[0]) and np.all(loo[1:] < 1e-3)  # t = 0 does not vary


STUDY = """
[study]
name = "kriging"
backend = "ishigami"
seed = 5
[scenario]
n_time = 4
[parameters.x1]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
[parameters.x2]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
[parameters.x3]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
[[methods]]
name = "gp"
kind = "kriging"
samples = 60
restarts = 0
surrogate_samples = 2000
sobol_samples = 256
"""


def test_study_summary_has_loo_sobol_and_the_kriging_entry(tmp_path):
    run_study(parse_study(STUDY), tmp_path, report=False)
    entry = json.loads((tmp_path / "summary.json").read_text())["methods"]["gp"]
    assert set(entry["sobol"]["total"]["y"]) == {"x1", "x2", "x3"}
    assert 0 < entry["loo_error"]["y"] < 1
    assert entry["kriging"]["kernel"] == "matern-5/2" and entry["kriging"]["components"]["y"] == 1
    assert entry["kriging"]["mean_predictive_std"]["y"] > 0
    assert (tmp_path / "gp.nc").exists()


def test_an_unknown_kernel_gets_a_did_you_mean():
    from uqmob.kriging.gp import make_kernel

    with pytest.raises(ValueError) as caught:
        make_kernel("matern52", 2)
    assert str(caught.value) == (
        "unknown kernel 'matern52' (did you mean 'matern-5/2'?); "
        "allowed: matern-3/2, matern-5/2, squared-exponential"
    )
