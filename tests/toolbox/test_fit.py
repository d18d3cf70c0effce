"""``uqmob fit``: a PCE fitted to stored runs equals the run's PCE; bad runs files get one clear
error each (exit code 2)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from uqmob.cli import main
from uqmob.store import read_method_file

PARAMETERS = "".join(
    f"""
[parameters.x{i}]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
units = "rad"
"""
    for i in (1, 2, 3)
)
STUDY = (
    """
[study]
name = "fit-me"
backend = "ishigami"
seed = 7
[scenario]
n_time = 4
"""
    + PARAMETERS
    + """
[[methods]]
name = "pce"
kind = "pce"
order = 3
design = "latin-hypercube"
samples = 60
sobol_bootstrap = 20
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 10
"""
)


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fit")
    (folder / "study.toml").write_text(STUDY)
    assert (
        main(["run", str(folder / "study.toml"), "--out", str(folder / "run"), "--quiet", "--no-report"]) == 0
    )
    return folder


def _coefficients(path):
    _, _, statistics, _ = read_method_file(path)
    return statistics


@pytest.mark.slow  # a whole study with its report (figures)
def test_fit_on_the_stored_runs_gives_the_runs_coefficients(stored, capsys):
    out = stored / "fitted"
    code = main(
        ["fit", str(stored / "study.toml"), "--runs", str(stored / "run" / "pce.nc"), "--out", str(out)]
    )
    assert code == 0, capsys.readouterr().err
    run, fitted = _coefficients(stored / "run" / "pce.nc"), _coefficients(out / "pce.nc")
    for name in ("y__coefficients", "y_t__coefficients"):
        np.testing.assert_allclose(fitted[name].values, run[name].values, rtol=1e-12, atol=1e-12)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["methods"]) == {"pce"}  # monte-carlo needs its own design
    assert summary["methods"]["pce"]["runs"] == 60
    assert 1 < summary["methods"]["pce"]["condition_number"] < 100  # a Latin hypercube is well spread
    assert "## Design conditioning (PCE regression matrix)" in (out / "report.md").read_text()


def test_fit_on_a_csv_of_scalar_runs(stored, capsys):
    design, runs, _, _ = read_method_file(stored / "run" / "pce.nc")
    frame = pd.DataFrame({f"x{i} [rad]": design[f"x{i}"].values for i in (1, 2, 3)})
    frame["y"] = runs["y"].values
    frame.to_csv(stored / "runs.csv", index=False)
    scalar = STUDY + '\n[analysis]\noutputs = ["y"]\n'
    (stored / "scalar.toml").write_text(scalar)
    out = stored / "from-csv"
    assert main(["fit", str(stored / "scalar.toml"), "--runs", str(stored / "runs.csv"), "--out", str(out),
                 "--no-report"]) == 0  # fmt: skip
    np.testing.assert_allclose(
        _coefficients(out / "pce.nc")["y__coefficients"].values,
        _coefficients(stored / "run" / "pce.nc")["y__coefficients"].values,
        rtol=1e-12,
        atol=1e-12,
    )


def _bad_csv(stored, name, edit):
    design, runs, _, _ = read_method_file(stored / "run" / "pce.nc")
    frame = pd.DataFrame({f"x{i} [rad]": design[f"x{i}"].values for i in (1, 2, 3)})
    frame["y"] = runs["y"].values
    frame = edit(frame)
    path = stored / f"{name}.csv"
    frame.to_csv(path, index=False)
    (stored / "scalar.toml").write_text(STUDY + '\n[analysis]\noutputs = ["y"]\n')
    return path


@pytest.mark.parametrize(
    ("name", "edit", "message"),
    [
        ("missing", lambda f: f.drop(columns="x2 [rad]"), "no column for parameter 'x2'"),
        ("units", lambda f: f.rename(columns={"x3 [rad]": "x3 [deg]"}), "column 'x3' is in deg; the study's"),
        ("nans", lambda f: f.assign(y=f["y"].where(f.index != 4)), "output 'y' is NaN in 1 run (sample 4)"),
        ("no-output", lambda f: f.drop(columns="y"), "no output 'y' ([analysis].outputs)"),
    ],
)
def test_bad_runs_files_get_one_clear_error(stored, capsys, name, edit, message):
    path = _bad_csv(stored, name, edit)
    code = main(
        ["fit", str(stored / "scalar.toml"), "--runs", str(path), "--out", str(stored / f"out-{name}")]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and str(path) in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_failed_run_marked_in_status_is_left_out(stored):
    path = _bad_csv(stored, "status", lambda f: f.assign(y=f["y"].where(f.index != 4), status="ok"))
    frame = pd.read_csv(path)
    frame.loc[4, "status"] = "diverged"
    frame.to_csv(path, index=False)
    out = stored / "out-status"
    tolerant = STUDY.replace("sobol_bootstrap = 20", "sobol_bootstrap = 20\nallow_failed_runs = true")
    (stored / "tolerant.toml").write_text(tolerant + '\n[analysis]\noutputs = ["y"]\n')
    assert (
        main(["fit", str(stored / "tolerant.toml"), "--runs", str(path), "--out", str(out), "--no-report"])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["methods"]["pce"]["failed_runs"] == 1


def test_netcdf_inputs_outside_the_support_are_refused(stored, capsys):
    design, runs, _, _ = read_method_file(stored / "run" / "pce.nc")
    data = xr.merge([design, runs.drop_vars("status")], compat="override")
    data["x1"] = data["x1"].copy(data=np.where(np.arange(60) == 2, 4.0, data["x1"].values))
    data.to_netcdf(stored / "outside.nc", engine="h5netcdf")
    code = main(["fit", str(stored / "study.toml"), "--runs", str(stored / "outside.nc"), "--out",
                 str(stored / "out-outside")])  # fmt: skip
    assert code == 2
    assert "parameter 'x1' = 4.0 (sample 2) is outside its support" in capsys.readouterr().err


def test_output_units_other_than_the_backends_are_refused_all_at_once(tmp_path):
    from uqmob.errors import UserInputError
    from uqmob.fitting.runs import read_runs
    from uqmob.parameters import ParameterSpace

    space = ParameterSpace.from_mapping({"k": {"distribution": "uniform", "lower": 0, "upper": 1}})
    path = tmp_path / "runs.csv"
    path.write_text("k,y [km],z [s],w [m]\n0.2,1,2,3\n0.6,2,3,4\n")
    with pytest.raises(UserInputError) as caught:
        read_runs(path, space, output_units={"y": "1", "z": "m", "w": "m"})
    lines = str(caught.value).splitlines()
    assert lines == [
        f"--runs {path}: output column 'y' is in km; the backend's output y is in 1",
        f"--runs {path}: output column 'z' is in s; the backend's output z is in m",
    ]
    _, runs = read_runs(path, space, output_units={"y": "km", "z": "s", "w": "m"})  # the same units
    assert set(runs.data_vars) == {"y", "z", "w", "status"}
    _, runs = read_runs(path, space)  # a backend that declares no outputs: nothing to compare
    assert runs["y"].attrs["units"] == "km"


ROVER_STUDY = """
[study]
name = "rover-fit"
backend = "numpy-rover"
seed = 1
[scenario]
soil = "toyoura-sand"
duration_s = 1.0
[parameters.cohesion]
distribution = "uniform"
lower = 100.0
upper = 900.0
[[methods]]
name = "pce"
kind = "pce"
order = 1
[analysis]
outputs = ["energy", "x"]
"""


@pytest.mark.slow  # builds the rover backend for its output template
def test_uqmob_fit_checks_output_units_against_the_backends_template(tmp_path, capsys):
    (tmp_path / "rover.toml").write_text(ROVER_STUDY)
    path = tmp_path / "runs.csv"
    rows = "\n".join(f"{c},{c / 100},{c / 1000}" for c in (150.0, 300.0, 450.0, 600.0, 750.0))
    path.write_text("cohesion [Pa],energy [kJ],x [km]\n" + rows + "\n")  # the template: J and m
    code = main(["fit", str(tmp_path / "rover.toml"), "--runs", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert f"--runs {path}: output column 'energy' is in kJ; the backend's output energy is in J" in err
    assert f"--runs {path}: output column 'x' is in km; the backend's output x is in m" in err
