"""Adaptive PCE designs in study files (``target_loo``, ``max_runs``): the run budget that a LOO
target saves against fixed budgets, every round through the run cache (a rerun simulates nothing, a
larger budget resumes where a smaller one stopped), the same numbers on every executor, the LOO
history in summary.json and the report, and bad settings reported with the key and value."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import uqmob
from uqmob.adaptive_runs import loo_history
from uqmob.errors import StudyError
from uqmob.methods import make_method
from uqmob.pce.adaptive_design import worst_loo

TARGET = 1e-3
SEED = 7  # the adaptive method's and the fixed budgets' design seed: the same Sobol' sequence
#: The sparse PCE of the issue's must-show (degree searched up to 12, no bootstrap: speed only).
PCE = {"kind": "pce", "fit": "lars", "order": 2, "max_order": 12, "design": "sobol", "sobol_bootstrap": 0}
#: Cheaper fits that reach their target in a few rounds (50 runs at this seed).
QUICK = {"max_order": 8, "target_loo": 1e-2}


def ishigami_study(methods: list[dict]) -> dict:
    uniform = {"distribution": "uniform", "lower": -math.pi, "upper": math.pi}
    return {
        "study": {"name": "adaptive", "backend": "ishigami", "seed": 1},
        "parameters": {name: dict(uniform) for name in ("x1", "x2", "x3")},
        "methods": methods,
        "analysis": {"outputs": ["y"]},
    }


def adaptive(**settings) -> dict:
    base = {"name": "adaptive", **PCE, "seed": SEED, "samples": 20, "batch": 10, "target_loo": TARGET}
    return {**base, "max_runs": 400, **settings}


@pytest.mark.slow
def test_reaches_the_target_with_fewer_runs_than_the_smallest_fixed_budget_that_does(tmp_path):
    budgets = (25, 50, 100)  # what one would pick up front, doubling (100 is the first that reaches)
    fixed = [{"name": f"fixed{b}", **PCE, "seed": SEED, "samples": b} for b in budgets]
    results = uqmob.run(ishigami_study([adaptive(), *fixed]), tmp_path, report=False)
    summary = json.loads((tmp_path / "summary.json").read_text())["methods"]
    history = summary["adaptive"]["loo_history"]
    assert history["target_reached"] and history["loo_error"][-1] <= TARGET
    n_adaptive = summary["adaptive"]["runs"]
    assert history["runs"] == list(range(20, n_adaptive + 1, 10))  # rounds of `batch` runs
    # the LOO error of each fixed budget, refitted here from its own runs, is the one summarised
    reached = [b for b in budgets if summary[f"fixed{b}"]["loo_error"]["y"] <= TARGET]
    assert reached, {b: summary[f"fixed{b}"]["loo_error"] for b in budgets}
    assert n_adaptive < min(reached), (n_adaptive, reached)
    # the summary's last LOO is the stored method's: refit its stored design and runs independently
    run = results.method_runs["adaptive"]
    settings = {k: v for k, v in PCE.items() if k != "kind"}
    method = make_method("pce", results.study.parameter_space(), **settings)
    y = run.runs[["y"]].assign_coords(sample=run.design["sample"].values)
    assert worst_loo(method.analyze(run.design, y)) == pytest.approx(history["loo_error"][-1], rel=1e-9)


def test_rerun_simulates_nothing_and_a_larger_budget_resumes(tmp_path):
    first = uqmob.run(ishigami_study([adaptive(max_runs=30, **QUICK)]), tmp_path, report=False)
    short = first.method_runs["adaptive"]
    assert short.n_runs == 30 and short.reused_runs == 0
    assert not loo_history(short).attrs["target_reached"]  # stopped by the budget
    # a bigger budget: the 30 runs are found in the cache, only the rounds after them are simulated
    resumed = uqmob.run(ishigami_study([adaptive(max_runs=400, **QUICK)]), tmp_path, report=False)
    grown = resumed.method_runs["adaptive"]
    assert grown.n_runs > 30 and grown.reused_runs == 30
    assert loo_history(grown).attrs["target_reached"]
    np.testing.assert_array_equal(loo_history(grown)["runs"].values[:2], [20, 30])
    np.testing.assert_array_equal(loo_history(grown)["loo_error"][:2], loo_history(short)["loo_error"])
    np.testing.assert_array_equal(grown.design["x1"].values[:30], short.design["x1"].values)
    # the same study again: every round rebuilt from the cache, nothing simulated, same numbers
    again = uqmob.run(ishigami_study([adaptive(max_runs=400, **QUICK)]), tmp_path, report=False)
    repeat = again.method_runs["adaptive"]
    assert repeat.reused_runs == repeat.n_runs == grown.n_runs
    assert loo_history(repeat).equals(loo_history(grown))
    # reopened from the store (uqmob report): the history comes back with the statistics
    reopened = uqmob.open_results(tmp_path)
    assert loo_history(reopened.method_runs["adaptive"])["loo_error"].equals(loo_history(grown)["loo_error"])


def test_history_in_summary_json_and_the_report_figure(tmp_path):
    # (a bootstrap: the report's interval table fails on a PCE without one, see the lead's report)
    study = ishigami_study([adaptive(max_runs=60, sobol_bootstrap=20, **QUICK, extension="d-optimal")])
    uqmob.run(study, tmp_path)
    entry = json.loads((tmp_path / "summary.json").read_text())["methods"]["adaptive"]
    history = entry["loo_history"]
    assert history["extension"] == "d-optimal" and history["max_runs"] == 60
    assert history["runs"][0] == 20 and history["runs"][-1] == entry["runs"] <= 60
    assert len(history["loo_error"]) == len(history["degree"]) == len(history["runs"])
    assert history["loo_error"][-1] == pytest.approx(entry["loo_error"]["y"], rel=1e-9)
    assert history["target_reached"] == (history["loo_error"][-1] <= QUICK["target_loo"])
    report = (tmp_path / "report.md").read_text()
    assert "## Adaptive designs (LOO error against runs)" in report
    assert "figures/loo_history.png" in report
    png = tmp_path / "figures" / "loo_history.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "tables" / "loo_history.csv").read_text().splitlines()
    assert len(table) == 1 + len(history["runs"])


@pytest.mark.slow
def test_the_same_rounds_on_every_executor():
    study = ishigami_study([adaptive(max_runs=60, **QUICK, extension="d-optimal")])
    serial = uqmob.run(study).method_runs["adaptive"]
    process = uqmob.run(study, executor="process", workers=2).method_runs["adaptive"]
    assert process.design.equals(serial.design)
    assert loo_history(process).equals(loo_history(serial))


def test_bad_adaptive_settings_name_the_method_key_and_value():
    methods = [
        {"name": "srsm", "kind": "pce", "target_loo": 1e-3, "max_runs": 50},  # srsm is the default design
        {"name": "big", **PCE, "target_loo": 1.5, "max_runs": 50},
        {"name": "small", **PCE, "samples": 20, "target_loo": 1e-3, "max_runs": 10},
        {"name": "budget", **PCE, "target_loo": 1e-3},
        {"name": "orphan", **PCE, "max_runs": 50},
        {"name": "lhs", **PCE, "design": "latin-hypercube", "target_loo": 1e-3, "max_runs": 50},
    ]
    with pytest.raises(StudyError) as info:
        uqmob.load_study(ishigami_study(methods))
    lines = str(info.value).splitlines()
    expected = [
        "(name 'srsm'): pce: setting target_loo = 0.001: an adaptive design grows a space-filling design",
        "(name 'big'): pce: setting target_loo = 1.5: must be a number in (0, 1)",
        "(name 'small'): pce: setting max_runs = 10: must be >= the 20 runs of the first round",
        "(name 'budget'): pce: setting target_loo = 0.001: needs max_runs",
        "(name 'orphan'): pce: setting max_runs = 50: needs target_loo",
        "(name 'lhs'): pce: setting extension = 'sobol' with design = 'latin-hypercube'",
    ]
    for text in expected:
        assert any(text in line for line in lines), (text, lines)
