"""The Python API (uqmob.load_study, uqmob.run, uqmob.open_results) on the analytic Ishigami backend.

Expected values come from the Ishigami function's closed-form moments and Sobol indices, from the
same study read as a TOML file, and from the study stored on disk and reopened.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import uqmob
from uqmob.errors import StudyError, UserInputError
from uqmob.results import UnsupportedQuery
from uqmob_analytic.functions import ishigami
from uqmob_analytic.ishigami import Ishigami

PI = math.pi
STUDY = {
    "study": {"name": "api-ishigami", "backend": "ishigami", "seed": 11},
    "scenario": {"n_time": 3},
    "parameters": {
        name: {"distribution": "uniform", "lower": -PI, "upper": PI} for name in ("x1", "x2", "x3")
    },
    "methods": [
        {"name": "pce", "kind": "pce", "order": 10, "sobol_bootstrap": 0},  # no intervals: faster
        {"name": "mc", "kind": "monte-carlo", "samples": 400},
    ],
}


@pytest.fixture(scope="module")
def results() -> uqmob.StudyResults:
    return uqmob.run(STUDY)


def test_a_dict_and_the_toml_file_it_stands_for_give_the_same_study(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(uqmob.load_study(STUDY).text)
    from_dict, from_file = uqmob.load_study(STUDY), uqmob.load_study(path)
    assert from_dict.text == from_file.text and from_dict.source == "<study dict>"
    for field in ("name", "backend", "seed", "scenario", "parameters", "methods", "analysis"):
        assert getattr(from_dict, field) == getattr(from_file, field), field
    assert uqmob.load_study(path.read_text()).sha256 == from_file.sha256  # TOML text too


def test_every_problem_of_a_dict_study_is_reported_at_once_under_its_source() -> None:
    bad = {**STUDY, "study": {"name": "bad", "backend": "ishigam", "seed": 1}, "methods": [{"name": "m"}]}
    bad["parameters"] = {"x1": {"distribution": "uniform", "lower": 1.0, "upper": None}}
    with pytest.raises(StudyError) as caught:
        uqmob.load_study(bad, source="cell 3")
    assert str(caught.value).splitlines() == [
        "cell 3: [parameters.x1].upper = None: a study value is a number, string, boolean, list or table"
    ]
    bad["parameters"] = {"x1": {"distribution": "uniform", "lower": 1.0, "upper": 2.0}}
    with pytest.raises(StudyError) as caught:
        uqmob.load_study(bad, source="cell 3")
    lines = str(caught.value).splitlines()
    assert all(line.startswith("cell 3: ") for line in lines) and len(lines) >= 2
    assert any("unknown backend 'ishigam' (did you mean 'ishigami'?)" in line for line in lines)
    assert any(line.startswith("cell 3: methods[0]") for line in lines)


def test_run_in_memory_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    small = {**STUDY, "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 8}]}
    out = uqmob.run(small)
    assert out.out_dir is None and list(tmp_path.iterdir()) == []
    assert out.runs()["status"].values.tolist() == ["ok"] * 8
    with pytest.raises(UserInputError, match="in memory"):
        out.write_report()


def test_pce_statistics_and_sobol_indices_match_the_closed_form(results) -> None:
    exact = Ishigami.analytic()
    stats = results.statistics("pce")["y"]
    assert float(stats.sel(statistic="mean")) == pytest.approx(exact["mean"], abs=0.01)
    assert float(stats.sel(statistic="std")) ** 2 == pytest.approx(exact["variance"], rel=0.01)
    sobol = results.sobol("pce")["y"]
    assert sobol.dims == ("index", "parameter")
    for name in ("x1", "x2", "x3"):
        for index in ("first", "total"):
            got = float(sobol.sel(index=index, parameter=name))
            assert got == pytest.approx(exact[index][name], abs=0.01), (index, name)


def test_method_none_stacks_the_methods_that_answer_along_uq_method(results) -> None:
    stats = results.statistics()
    assert stats["uq_method"].values.tolist() == ["pce", "mc"]
    assert stats["kind"].values.tolist() == ["pce", "monte-carlo"]
    assert stats["statistic"].values.tolist() == ["mean", "std"]
    median = results.statistics("mc", quantiles=(0.5,))["y"].sel(statistic="q50")
    assert float(median) == float(np.median(results.runs("mc")["y"]))
    # the Monte Carlo mean agrees with the PCE's within four of its standard errors
    mean, std = stats["y"].sel(statistic="mean"), stats["y"].sel(statistic="std")
    gap = abs(float(mean.sel(uq_method="mc")) - float(mean.sel(uq_method="pce")))
    assert gap < 4 * float(std.sel(uq_method="mc")) / math.sqrt(400)
    # only the PCE answers sobol(); asking Monte Carlo by name says who can
    assert results.sobol()["uq_method"].values.tolist() == ["pce"]
    with pytest.raises(UnsupportedQuery, match="pce and kriging and sobol-sampling can"):
        results.sobol("mc")
    with pytest.raises(UserInputError, match="2 methods: pce, mc; choose one"):
        results.runs()
    with pytest.raises(UserInputError, match="did you mean 'mc'"):
        results.statistics("mcc")


def test_the_surrogate_reproduces_the_function_at_new_inputs(results) -> None:
    surrogate = results.surrogate()  # the only PCE method
    assert surrogate.parameters == ("x1", "x2", "x3") and "y" in surrogate.outputs
    rng = np.random.default_rng(5)
    points = rng.uniform(-2.5, 2.5, size=(3, 50))
    got = surrogate(dict(zip(("x1", "x2", "x3"), points, strict=True)))
    exact = ishigami(points, 7.0, 0.1)
    assert got["y"].dims == ("sample",)
    assert np.sqrt(np.mean((got["y"].values - exact) ** 2)) < 0.05 * np.std(exact)
    # a Dataset gives the same; a number stands for every sample
    as_dataset = xr.Dataset({n: ("sample", p) for n, p in zip(("x1", "x2", "x3"), points, strict=True)})
    xr.testing.assert_allclose(surrogate(as_dataset), got)
    one = surrogate({"x1": points[0], "x2": 0.5, "x3": points[2]})["y"].values
    repeated = surrogate({"x1": points[0], "x2": [0.5] * 50, "x3": points[2]})["y"].values
    np.testing.assert_allclose(one, repeated)
    with pytest.raises(UserInputError, match="'x4': not a parameter of the study"):
        surrogate({"x1": 0.0, "x2": 0.0, "x3": 0.0, "x4": 1.0})


def test_runs_hold_inputs_outputs_and_status(results) -> None:
    runs = results.runs("mc")
    assert runs.sizes["sample"] == 400
    inputs = [runs[n].values for n in ("x1", "x2", "x3")]
    np.testing.assert_allclose(runs["y"].values, ishigami(inputs, 7.0, 0.1))


def test_a_stored_study_reopens_with_the_same_numbers(tmp_path: Path) -> None:
    small = {**STUDY, "methods": [{"name": "pce", "kind": "pce", "order": 3, "sobol_bootstrap": 0},
                                  {"name": "mc", "kind": "monte-carlo", "samples": 40}]}  # fmt: skip
    in_memory = uqmob.run(small)
    stored = uqmob.run(small, tmp_path / "out", report=False)
    again = uqmob.open_results(tmp_path / "out")
    assert isinstance(again, uqmob.StudyResults) and again.methods == ("pce", "mc")
    for query in ("statistics", "sobol"):
        xr.testing.assert_identical(getattr(again, query)(), getattr(stored, query)())
        xr.testing.assert_identical(getattr(again, query)(), getattr(in_memory, query)())
    xr.testing.assert_identical(again.runs("mc")[["x1", "y"]], in_memory.runs("mc")[["x1", "y"]])
    assert (tmp_path / "out" / "summary.json").is_file()
    # in-memory results stored afterwards reopen the same, without running again
    saved = in_memory.save(tmp_path / "saved", report=False)
    assert saved.out_dir == tmp_path / "saved" and not (tmp_path / "saved" / "runs").exists()
    xr.testing.assert_identical(uqmob.open_results(tmp_path / "saved").statistics(), in_memory.statistics())


def test_load_backend_takes_keyword_options() -> None:
    from uqmob.registry import load_backend

    assert load_backend("numpy-rover", gravity=1.62).gravity == 1.62
    assert load_backend("numpy-rover", {"gravity": 3.7}).gravity == 3.7  # the mapping form
    with pytest.raises(UserInputError, match=r"\[backend\].gravty = 1.62: unknown option \(did you mean"):
        load_backend("numpy-rover", gravty=1.62)


def test_a_dict_study_takes_numpy_arrays_of_any_dimension() -> None:
    from uqmob.api import study_toml

    matrix = np.array([[1.0, 0.3, 0.0], [0.3, 1.0, -0.2], [0.0, -0.2, 1.0]])
    as_arrays = {**STUDY, "correlation": {"matrix": matrix}}
    as_lists = {**STUDY, "correlation": {"matrix": [[1.0, 0.3, 0.0], [0.3, 1.0, -0.2], [0.0, -0.2, 1.0]]}}
    study = uqmob.load_study(as_arrays)
    assert study.text == uqmob.load_study(as_lists).text
    assert "matrix = [[1.0, 0.3, 0.0], [0.3, 1.0, -0.2], [0.0, -0.2, 1.0]]" in study.text
    np.testing.assert_array_equal(np.array(study.correlation), matrix)
    cube = study_toml({"study": {"name": "s"}, "extra": {"grid": np.arange(8).reshape(2, 2, 2)}})
    assert "grid = [[[0, 1], [2, 3]], [[4, 5], [6, 7]]]" in cube
