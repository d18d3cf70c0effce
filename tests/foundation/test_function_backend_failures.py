"""function_backend keeps the user's failure reason and marks non-finite outputs as failed."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from uqmob.backend import OutputInfo, ParameterInfo, function_backend
from uqmob.contract import contract_problems
from uqmob.runner import combine_samples


@function_backend(
    "soft-soil",
    [ParameterInfo("cohesion", "Pa", 800.0, "soil cohesion")],
    {"sinkage": OutputInfo("m", dims=("time",)), "speed": OutputInfo("m/s")},
    coords={"time": np.linspace(0.0, 1.0, 3)},
)
def SoftSoil(params, scenario):
    """Sinks linearly in time; cannot move below 100 Pa, and overflows above 1e6 Pa."""
    c = params["cohesion"]
    if c < 100.0:
        raise ValueError(f"cohesion {c} Pa: soil too soft to drive on")
    return {"sinkage": np.linspace(0.0, 1.0, 3) / c, "speed": math.inf if c > 1e6 else 0.1}


def _inputs(values):
    return xr.Dataset({"cohesion": ("sample", np.asarray(values, dtype=float))})


def test_a_batch_where_every_sample_raises_keeps_the_reasons():
    out = SoftSoil().simulate(_inputs([10.0, 50.0]), {})
    assert list(out.data_vars) == ["status"]
    assert out["status"].values.tolist() == [
        "ValueError: cohesion 10.0 Pa: soil too soft to drive on",
        "ValueError: cohesion 50.0 Pa: soil too soft to drive on",
    ]
    assert contract_problems(out, n_samples=2) == []
    # joined with a batch that worked, the failed samples get NaN outputs of the right shape
    good = SoftSoil().simulate(_inputs([200.0]), {})
    joined = combine_samples([out, good])
    assert joined["sinkage"].shape == (3, 3) and np.isnan(joined["sinkage"].values[:2]).all()
    np.testing.assert_allclose(joined["sinkage"].values[2], np.linspace(0.0, 1.0, 3) / 200.0)


def test_non_finite_outputs_are_failed_runs():
    out = SoftSoil().simulate(_inputs([200.0, 2e6, 10.0]), {})
    assert out["status"].values.tolist() == [
        "ok",
        "non-finite output",
        "ValueError: cohesion 10.0 Pa: soil too soft to drive on",
    ]
    assert out["sinkage"].shape == (3, 3) and np.isnan(out["sinkage"].values[2]).all()
