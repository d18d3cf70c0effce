"""``--predict``: the next study runs the posterior draws themselves (their skewness and dependence kept)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import uqmob
from uqmob.calibration.posterior import write_posterior
from uqmob.calibration.predict import posterior_study_dict
from uqmob.calibration.workflow import CalibrationResult
from uqmob.errors import UserInputError

NEXT = """
[study]
name = "next"
backend = "ishigami"
seed = 4

[parameters.x1]
distribution = "uniform"
lower = -3.14159
upper = 3.14159

[parameters.x2]
distribution = "uniform"
lower = -3.14159
upper = 3.14159

[parameters.x3]
distribution = "uniform"
lower = -3.14159
upper = 3.14159

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 400
"""


def _skewed_posterior(tmp_path) -> CalibrationResult:
    """Draws of (x1, x2): x1 skewed (a shifted lognormal), x2 tied to it; written as calibrate writes them."""
    rng = np.random.default_rng(0)
    x1 = -1.0 + rng.lognormal(0.0, 0.5, 400)
    x2 = 0.5 * x1 + 0.1 * rng.standard_normal(400)
    x1, x2 = np.clip(x1, -3.1, 3.1), np.clip(x2, -3.1, 3.1)
    draws = xr.Dataset({"x1": ("sample", x1), "x2": ("sample", x2)})
    summary = {
        "parameters": {
            n: {"mean": float(v.mean()), "std": float(v.std()), "prior_support": [-3.14159, 3.14159]}
            for n, v in (("x1", x1), ("x2", x2))
        },
        "correlation": {"x1": {"x1": 1.0, "x2": 0.98}, "x2": {"x1": 0.98, "x2": 1.0}},
    }
    write_posterior(tmp_path / "cal", summary, draws)
    return CalibrationResult(summary, draws, None, np.zeros((1, 1, 2)), out=tmp_path / "cal")  # type: ignore[arg-type]


def test_the_next_study_draws_the_posterior_rows_and_keeps_the_rest(tmp_path):
    result = _skewed_posterior(tmp_path)
    study = uqmob.load_study(NEXT)
    data = posterior_study_dict(study, result)
    assert set(data["parameters"]) == {"x3"}  # the uncalibrated input keeps its own definition
    assert data["parameters_from_samples"]["parameters"] == ["x1", "x2"]
    assert "correlation" not in data  # the draws carry the dependence themselves
    ran = uqmob.run(uqmob.load_study(data), None)
    inputs = ran.runs("mc")
    posterior = xr.open_dataset(tmp_path / "cal" / "posterior.nc", engine="h5netcdf")
    # Monte Carlo ran posterior rows themselves: every (x1, x2) pair is a row of the file
    rows = {
        (round(a, 12), round(b, 12))
        for a, b in zip(posterior["x1"].values, posterior["x2"].values, strict=True)
    }
    ran_pairs = {
        (round(a, 12), round(b, 12)) for a, b in zip(inputs["x1"].values, inputs["x2"].values, strict=True)
    }
    assert ran_pairs <= rows and len(ran_pairs) == 400
    # so the skewness survives, which a moment-matched normal would lose
    x1 = inputs["x1"].values
    skew = float(np.mean((x1 - x1.mean()) ** 3) / x1.std() ** 3)
    assert skew > 1.0


def test_a_calibration_in_memory_falls_back_to_moment_matched_normals(tmp_path):
    result = _skewed_posterior(tmp_path)
    result.out = None
    data = posterior_study_dict(uqmob.load_study(NEXT), result)
    assert data["parameters"]["x1"]["distribution"] == "truncated-normal"
    assert data["correlation"] == {"pairs": [{"pair": ["x1", "x2"], "rho": 0.98}]}


def test_a_next_study_that_already_draws_inputs_is_refused(tmp_path):
    result = _skewed_posterior(tmp_path)

    class Next:
        source = "next.toml"
        text = NEXT + '\n[parameters_from_samples]\nfile = "x.csv"\nparameters = ["x4"]\n'

    with pytest.raises(UserInputError, match="already draws inputs"):
        posterior_study_dict(Next(), result)


def test_correlation_pairs_of_calibrated_inputs_give_way_to_the_draws(tmp_path):
    result = _skewed_posterior(tmp_path)
    text = NEXT + '\n[correlation]\npairs = [{pair = ["x1", "x2"], rho = 0.3}]\n'

    class Next:
        source = "next.toml"

    Next.text = text
    data = posterior_study_dict(Next(), result)
    assert "correlation" not in data  # the draws' own dependence replaces the prior's
    Next.text = NEXT + '\n[correlation]\npairs = [{pair = ["x1", "x3"], rho = 0.3}]\n'
    with pytest.raises(
        UserInputError, match="ties calibrated 'x1' to an input the calibration did not touch"
    ):
        posterior_study_dict(Next(), result)
