"""Every design of a study runs through uqmob.design_runs: the same batches, cache and warm-up choices."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

import uqmob
from uqmob.backend import OutputInfo, ParameterInfo, ScenarioKey, function_backend
from uqmob.design_runs import FolderDesignRunner
from uqmob.executors import make_executor
from uqmob.registry import register_backend, unregister_backend


@pytest.fixture
def chooser() -> Iterator[type]:
    """y = a * step + sin(3 a); its warm-up chooses step = 0.5, and a run with step 'auto' fails:
    what a worker that never saw the warm-up's choice would do."""

    @function_backend(
        "test-design-chooser",
        [ParameterInfo("a", "1", 0.0, "input")],
        {"y": OutputInfo("1")},
        scenario_keys=[ScenarioKey("step", "a step, or 'auto'", "auto")],
    )
    def Chooser(params, scenario):
        if scenario["step"] == "auto":
            raise ValueError("the step was chosen again")
        return {"y": params["a"] * scenario["step"] + math.sin(3.0 * params["a"])}

    Chooser.warm_up = lambda self, scenario: {"step": 0.5}
    register_backend(Chooser)
    yield Chooser
    unregister_backend("test-design-chooser")


def study_of(methods: list[dict[str, Any]]) -> Any:
    return uqmob.load_study(
        {
            "study": {"name": "chooser", "backend": "test-design-chooser", "seed": 1},
            "parameters": {"a": {"distribution": "uniform", "lower": -1.0, "upper": 1.0}},
            "methods": methods,
        }
    )


def test_an_adaptive_pce_runs_its_later_rounds_with_the_warm_ups_choice(chooser) -> None:
    """The later rounds of a target_loo PCE sent the study's own scenario (step = 'auto'): every
    run of those rounds failed. They go through the same DesignRuns now."""
    adaptive = {
        "name": "adaptive", "kind": "pce", "fit": "lars", "order": 2, "max_order": 8, "design": "sobol",
        "samples": 8, "batch": 4, "target_loo": 1e-12, "max_runs": 16, "sobol_bootstrap": 0,
    }  # fmt: skip
    run = uqmob.run(study_of([adaptive])).method_runs["adaptive"]
    assert run.n_runs == 16  # the target is out of reach: every round was run
    assert run.failed_runs == 0
    a = run.design["a"].values
    np.testing.assert_allclose(run.runs["y"].values, 0.5 * a + np.sin(3.0 * a), rtol=1e-12)


def test_calibrates_runner_gives_the_runs_a_method_sees(chooser, tmp_path) -> None:
    study = study_of([{"name": "mc", "kind": "monte-carlo", "samples": 6}])
    design = study.make_methods()["mc"].design(5)
    runner = FolderDesignRunner(study, make_executor("serial"), tmp_path / "runs")
    runs = runner.run(design)
    assert runner.chosen == {"step": 0.5}
    assert set(runs.data_vars) == {"y", "status"}  # no run_key, no compute_time_s
    assert runs["status"].values.tolist() == ["ok"] * 6
    a = design["a"].values
    np.testing.assert_allclose(runs["y"].values, 0.5 * a + np.sin(3.0 * a), rtol=1e-12)
    again = FolderDesignRunner(study, make_executor("serial"), tmp_path / "runs")
    assert again.run(design)["y"].equals(runs["y"]) and again.design_runs.warmed_up is False  # all cached
