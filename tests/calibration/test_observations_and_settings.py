"""Observation files and the [calibration] table: every mistake is one clear line naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from uqmob.calibration import Observations, read_observations
from uqmob.errors import StudyError, UserInputError
from uqmob.study import parse_study


def _write(tmp_path: Path, text: str, name: str = "obs.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_with_units_wheels_and_missing_cells(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        "time,x [m],slip_ratio[front_left] [1],slip_ratio[rear_left] [1]\n0,0.0,0.1,0.2\n2,0.3,,0.25\n",
    )
    obs = read_observations(path)
    assert obs.outputs == ("x", "slip_ratio")
    assert obs.data["slip_ratio"].dims == ("time", "wheel")
    assert list(obs.data["wheel"].values) == ["front_left", "rear_left"]
    assert obs.n_observations == 5  # one cell empty
    assert obs.labels[-1] == "slip_ratio[rear_left] at t = 2 s"
    np.testing.assert_array_equal(obs.time_of_each, [0, 2, 0, 0, 2])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x\n0,1\n", "no time column"),
        ("time,x\n1,0\n0,1\n", "time: must increase strictly"),
        ("time,x\n0,abc\n", "column 'x': 'abc' is not a finite number"),
        ("time,X Position\n0,1\n", "name outputs snake_case"),
        ("time\n0\n", "no observed output"),
    ],
)
def test_bad_csv_files_name_the_problem(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(UserInputError) as caught:
        read_observations(path)
    assert message in str(caught.value)
    assert str(path) in str(caught.value)


def test_netcdf_observations_and_bad_dims(tmp_path: Path) -> None:
    good = xr.Dataset({"y": ("time", [0.0, 0.1], {"units": "m"})}, coords={"time": [0.0, 2.0]})
    good.to_netcdf(tmp_path / "good.nc", engine="h5netcdf")
    assert read_observations(tmp_path / "good.nc").data["y"].attrs["units"] == "m"
    bad = xr.Dataset({"y": ("step", [0.0, 0.1])})
    bad.to_netcdf(tmp_path / "bad.nc", engine="h5netcdf")
    with pytest.raises(UserInputError, match="no 'time' dim"):
        read_observations(tmp_path / "bad.nc")


def test_observations_checked_against_the_model_all_at_once() -> None:
    runs = xr.Dataset(
        {
            "x": (("sample", "time"), np.zeros((2, 3)), {"units": "m"}),
            "slip_ratio": (("sample", "time", "wheel"), np.zeros((2, 3, 1)), {"units": "1"}),
        },
        coords={"time": [0.0, 1.0, 2.0], "wheel": ["front_left"]},
    )
    obs = Observations(
        xr.Dataset(
            {
                "x": ("time", [0.0, 1.0], {"units": "cm"}),
                "z": ("time", [0.0, 1.0]),
                "slip_ratio": ("time", [0.1, 0.2]),
            },
            coords={"time": [0.0, 5.0]},
        ),
        "obs.nc",
    )
    with pytest.raises(UserInputError) as caught:
        obs.check_against(runs)
    lines = str(caught.value).splitlines()
    assert any("x: units 'cm' differ from the backend's 'm'" in line for line in lines)
    assert any("observed output 'z' is not an output" in line for line in lines)
    assert any("slip_ratio: the backend gives it per wheel" in line for line in lines)
    assert any("outside the simulated 0 to 2 s" in line for line in lines)


def test_model_values_interpolate_in_time() -> None:
    runs = xr.Dataset(
        {"x": (("sample", "time"), [[0.0, 1.0, 2.0], [0.0, 2.0, 4.0]])}, coords={"time": [0, 1, 2]}
    )
    obs = Observations(xr.Dataset({"x": ("time", [0.5, 1.5])}, coords={"time": [0.5, 1.5]}))
    np.testing.assert_allclose(obs.model_values(runs), [[0.5, 1.5], [1.0, 3.0]])


STUDY = """
[study]
name = "c"
backend = "ishigami"
seed = 1
[parameters.x1]
distribution = "uniform"
lower = -3.0
upper = 3.0
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 4
[calibration]
noise_std = {y = -0.1}
walkers = 7
[correlation]
pairs = [{pair = ["x1", "x9"], rho = 0.5}]
"""


def test_validate_reports_calibration_and_correlation_problems_with_the_rest() -> None:
    with pytest.raises(StudyError) as caught:
        parse_study(STUDY, "c.toml")
    text = str(caught.value)
    assert "c.toml: [calibration].noise_std.y = -0.1: must be a number > 0" in text
    assert "c.toml: [calibration].walkers = 7: must be even" in text
    assert "c.toml: [correlation].pairs[0].pair: 'x9' is not a parameter" in text


def test_posterior_for_a_next_study_keeps_the_prior_support() -> None:
    """A bounded prior's posterior stays inside the prior's support in the next study."""
    from uqmob.calibration.posterior import summarize_posterior
    from uqmob.calibration.workflow import CalibrationResult
    from uqmob.parameters import ParameterSpace

    space = ParameterSpace.from_mapping(
        {
            "u": {"distribution": "uniform", "lower": 0.0, "upper": 1.0},
            "k": {"distribution": "lognormal", "mean": 1.0, "std": 0.1},
            "n": {"distribution": "normal", "mean": 0.0, "std": 1.0},
        }
    )
    rng = np.random.default_rng(0)
    draws = xr.Dataset(
        {
            "u": ("sample", 0.02 + 0.01 * rng.standard_normal(500)),  # pressed against the lower bound
            "k": ("sample", 1.0 + 0.05 * rng.standard_normal(500)),
            "n": ("sample", rng.standard_normal(500)),
        }
    )
    result = CalibrationResult(summarize_posterior(space, draws), draws, None, np.empty((0, 0, 0)))  # type: ignore[arg-type]
    definitions = result.posterior_parameters()
    assert definitions["u"]["distribution"] == "truncated-normal"
    assert (definitions["u"]["lower"], definitions["u"]["upper"]) == (0.0, 1.0)
    assert definitions["k"]["distribution"] == "truncated-normal" and definitions["k"]["lower"] == 0.0
    assert definitions["n"] == {
        "distribution": "normal",
        "mean": pytest.approx(0.0, abs=0.1),
        "std": pytest.approx(1.0, rel=0.1),
    }
    # the definitions make a valid parameter space (the next study's)
    ParameterSpace.from_mapping(definitions)
