"""A backend defined in a test module -- not installed, no entry point -- runs a study serially and
on the process and Dask executors, named by its class in the study dict or registered by name.

The model is linear, ``y = a + 2 b`` and ``y_t = (a + 2 b) t``, so an order-1 PCE is exact: mean
``mu_a + 2 mu_b`` and variance ``s_a^2 + 4 s_b^2`` (independent normal inputs).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import xarray as xr

import uqmob
from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey
from uqmob.errors import StudyError, UserInputError
from uqmob.executors import ProcessExecutor
from uqmob.registry import backend_names, list_backends, unregister_backend

MU_A, S_A, MU_B, S_B = 1.0, 0.2, -0.5, 0.1


class LinearModel(BaseBackend):
    """Defined here only: workers import this test module to rebuild it (pickled by reference)."""

    name = "api-test-linear"
    description = "y = a + 2 b (and y times t)"
    PARAMETERS = (ParameterInfo("a", "m", 1.0, "first term"), ParameterInfo("b", "m", 0.0, "second term"))
    SCENARIO_KEYS = (ScenarioKey("n_time", "time steps of y_t", 4),)

    def simulate(self, inputs: xr.Dataset, scenario) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        sc = self.resolve_scenario(scenario)
        p = self.parameter_values(inputs, sc)
        y = p["a"] + 2.0 * p["b"]
        t = np.linspace(0.0, 1.0, int(sc["n_time"]))
        return xr.Dataset(
            {
                "y": ("sample", y, {"units": "m"}),
                "y_t": (("sample", "time"), y[:, None] * t, {"units": "m"}),
                "status": ("sample", np.full(y.size, "ok", dtype=object)),
            },
            coords={"sample": inputs["sample"].values, "time": ("time", t, {"units": "s"})},
        )


def study(backend: object, name: str = "unpackaged") -> dict:
    return {
        "study": {"name": name, "backend": backend, "seed": 3},
        "scenario": {"n_time": 3},
        "parameters": {
            "a": {"distribution": "normal", "mean": MU_A, "std": S_A},
            "b": {"distribution": "normal", "mean": MU_B, "std": S_B},
        },
        "methods": [
            {"name": "pce", "kind": "pce", "order": 1, "sobol_bootstrap": 0},
            {"name": "mc", "kind": "monte-carlo", "samples": 40},
        ],
    }


@pytest.fixture
def clean_registry() -> Iterator[None]:
    yield
    for name in ("api-test-linear", "api-test-local", "linear-by-name"):
        unregister_backend(name)


def check_exact(results: uqmob.StudyResults) -> None:
    stats = results.statistics("pce")["y"]
    assert float(stats.sel(statistic="mean")) == pytest.approx(MU_A + 2 * MU_B, abs=1e-12)
    assert float(stats.sel(statistic="std")) == pytest.approx(np.sqrt(S_A**2 + 4 * S_B**2), rel=1e-10)
    sobol = results.sobol("pce")["y"].sel(index="first")
    assert sobol.sel(parameter="a").item() == pytest.approx(S_A**2 / (S_A**2 + 4 * S_B**2), rel=1e-10)


def test_a_class_in_the_study_dict_runs_serially(clean_registry) -> None:
    check_exact(uqmob.run(study(LinearModel)))
    assert "api-test-linear" in backend_names()  # named by its class: registered under its name
    assert list_backends()["api-test-linear"].value == f"{__name__}:LinearModel"


@pytest.mark.slow  # starting worker processes takes seconds
def test_the_class_runs_on_worker_processes_that_never_registered_it(clean_registry) -> None:
    serial = uqmob.run(study(LinearModel))
    with ProcessExecutor(workers=2) as executor:
        parallel = uqmob.run(study(LinearModel), executor=executor, batch_size=16)
    check_exact(parallel)
    # same seed, same runs, whatever the executor and the batches
    names = ["a", "b", "y", "y_t"]
    xr.testing.assert_identical(parallel.runs("mc")[names], serial.runs("mc")[names])


@pytest.mark.slow
def test_a_class_no_worker_can_import_travels_by_value(clean_registry) -> None:
    # defined inside a function, as in a notebook cell: a worker cannot import it by name
    class LocalModel(LinearModel):
        name = "api-test-local"

    with ProcessExecutor(workers=1) as executor:
        results = uqmob.run(study(LocalModel), executor=executor)
    check_exact(results)


def test_register_backend_then_name_it(clean_registry) -> None:
    uqmob.register_backend(LinearModel, name="linear-by-name")
    check_exact(uqmob.run(study("linear-by-name")))
    assert uqmob.load_backend("linear-by-name").name == "api-test-linear"


def test_mistakes_in_naming_a_backend_are_clear(clean_registry) -> None:
    with pytest.raises(UserInputError, match="the name 'ishigami' is taken by the installed backend"):
        uqmob.register_backend(LinearModel, name="ishigami")
    with pytest.raises(UserInputError, match="is not a class"):
        uqmob.register_backend(LinearModel())
    with pytest.raises(UserInputError, match="lacks parameters, scenario_keys, simulate"):
        uqmob.register_backend(dict, name="not-a-backend")
    with pytest.raises(StudyError, match=r"<study dict>: \[study\].backend = LinearModel\(...\): give the"):
        uqmob.load_study(study(LinearModel()))


@pytest.mark.slow
def test_a_registered_class_runs_on_dask_workers(clean_registry) -> None:
    check_exact(uqmob.run(study(LinearModel), executor="dask", workers=1))


def test_runs_of_an_edited_class_are_not_reused(clean_registry, tmp_path) -> None:
    out = tmp_path / "out"
    first = uqmob.run(study(LinearModel), out, report=False)
    assert first.method_runs["mc"].reused_runs == 0
    again = uqmob.run(study(LinearModel), out, report=False)  # the same class: every run reused
    assert again.method_runs["mc"].reused_runs == 40

    class LinearModel3(LinearModel):  # the "same" model, edited: y = a + 3 b
        name = "api-test-linear"

        def simulate(self, inputs, scenario):
            out = super().simulate(inputs, scenario)
            return out.assign(y=out["y"] + inputs["b"].values)

    edited = uqmob.run(study(LinearModel3), out, report=False)
    assert edited.method_runs["mc"].reused_runs == 0
    mean = float(edited.statistics("pce")["y"].sel(statistic="mean"))
    assert mean == pytest.approx(MU_A + 3 * MU_B, abs=1e-12)
