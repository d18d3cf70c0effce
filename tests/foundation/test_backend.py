"""The Backend protocol helpers, function_backend and the data contract validators."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import xarray as xr

from uqmob.backend import Backend, OutputInfo, ParameterInfo, ScenarioKey, function_backend, nominal_inputs
from uqmob.contract import contract_problems, failure_reasons, ok_mask
from uqmob.errors import ParameterError, ScenarioError, StudyError, UserInputError
from uqmob.testing import check_backend
from uqmob_analytic.ishigami import Ishigami


@function_backend(
    "flaky",
    [ParameterInfo("u", "1", 0.5, "input in [0, 1]")],
    {"v": OutputInfo("1"), "series": OutputInfo("m", dims=("time",))},
    scenario_keys=[ScenarioKey("fail_above", "inputs above this raise", 10.0)],
    description="fails for large inputs",
)
def Flaky(params, scenario):
    if params["u"] > scenario["fail_above"]:
        raise RuntimeError("input too large")
    if params["u"] < 0:
        return {"v": np.nan, "series": [0.0, 0.0]}
    return {"v": params["u"] ** 2, "series": [params["u"], 2 * params["u"]]}


def test_function_backend_is_a_backend_and_conforms() -> None:
    backend = Flaky()
    assert isinstance(backend, Backend)
    assert backend.name == "flaky" and backend.description == "fails for large inputs"
    check_backend(backend)


def test_function_backend_pickles_by_reference() -> None:
    clone = pickle.loads(pickle.dumps(Flaky()))
    assert type(clone) is Flaky


def test_failed_samples_are_data_not_crashes() -> None:
    inputs = xr.Dataset({"u": ("sample", [0.5, 2.0, -1.0])}, coords={"sample": [0, 1, 2]})
    out = Flaky().simulate(inputs, {"fail_above": 1.0})
    assert out["status"].values[0] == "ok"
    assert out["status"].values[1] == "RuntimeError: input too large"
    assert np.isnan(out["v"].values[1]) and np.isnan(out["series"].values[1]).all()
    assert ok_mask(out).values.tolist() == [True, False, False]  # NaN output counts as failed too
    assert failure_reasons(out) == ["ok", "RuntimeError: input too large", "non-finite output"]
    assert out["v"].values[0] == 0.25


def test_unknown_parameter_and_scenario_key_get_suggestions() -> None:
    inputs = xr.Dataset({"x_1": ("sample", [0.0])})
    with pytest.raises(ParameterError, match=r"unknown parameter 'x_1' \(did you mean 'x1'\?\)"):
        Ishigami().simulate(inputs, {})
    with pytest.raises(ScenarioError, match=r"unknown scenario key 'aa' \(did you mean 'a'\?\)"):
        Ishigami().simulate(nominal_inputs(Ishigami()), {"aa": 1})


def test_missing_parameters_take_their_nominal_values() -> None:
    out = Ishigami().simulate(xr.Dataset({"x2": ("sample", [np.pi / 2])}), {})
    assert out["y"].values[0] == pytest.approx(7.0)  # sin(0) + 7 sin(pi/2)^2 + 0


def test_contract_problems_lists_every_problem() -> None:
    ds = xr.Dataset(
        {
            "Good_name": ("sample", [1.0]),
            "x": ("sample", [1.0], {"units": "m"}),
            "static": ("time", [1.0], {"units": "m"}),
            "status": ("sample", np.array([""], dtype=object)),
        }
    )
    problems = contract_problems(ds, n_samples=2)
    assert "output has 1 samples, expected 2" in problems
    assert "variable 'Good_name' is not snake_case" in problems
    assert "variable 'Good_name' has no attrs['units'] string" in problems
    assert "variable 'static' has no 'sample' dim (dims: ['time'])" in problems
    assert any("'status' values must be non-empty strings" in p for p in problems)
    assert contract_problems(ds[["x"]]) == []


def test_error_hierarchy_separates_user_mistakes() -> None:
    for cls in (ParameterError, ScenarioError, StudyError):
        assert issubclass(cls, UserInputError) and issubclass(cls, ValueError)
    err = StudyError(["a.toml: [study].seed = 'x': must be an integer", "a.toml: [methods] is empty"])
    assert err.problems[1] == "a.toml: [methods] is empty"
    assert str(err).count("\n") == 1


def test_function_backend_rejects_bad_declarations() -> None:
    with pytest.raises(ParameterError, match="'Bad'"):
        function_backend("x", [ParameterInfo("Bad", "1", 0.0, "d")], {"y": OutputInfo("1")})
