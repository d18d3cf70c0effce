"""A backend that raises or returns NaN for some samples: the study completes without them."""

from __future__ import annotations

import numpy as np
import pytest
from runner_helpers import ishigami_study, read_summary

from uqmob.runner import run_study
from uqmob.study import parse_study

METHODS = (
    '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 200\n',
    '\n[[methods]]\nname = "pce"\nkind = "pce"\norder = 3\ndesign = "latin-hypercube"\nsamples = 60\n'
    "allow_failed_runs = true\n",
)


def _ishigami(x1, x2, x3, a=7.0, b=0.1):
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)


def _expected_failures(design):
    x1, x2, x3 = (design[n].values for n in ("x1", "x2", "x3"))
    return (x1 > 2.0) | (x2 < -2.5) | (x3 > 2.8)


@pytest.mark.slow
def test_failed_runs_are_counted_and_left_out(plugins, tmp_path):
    study = parse_study(ishigami_study(backend="test-flaky", methods=METHODS), "flaky.toml")
    out = run_study(study, tmp_path / "out", batch_size=25, report=True)

    mc = out.methods["mc"]
    failed = _expected_failures(mc.design)
    assert failed.sum() > 20  # the three failure regions really are hit
    assert mc.failed_runs == mc.result.n_failed == int(failed.sum())
    status = np.asarray(mc.runs["status"].values, dtype=str)
    x = {n: mc.design[n].values for n in ("x1", "x2", "x3")}
    assert all(s.startswith("ValueError: x1 > 2") for s in status[x["x1"] > 2.0])
    assert set(status[(x["x1"] <= 2.0) & (x["x3"] > 2.8)]) == {"diverged"}
    assert set(status[(x["x1"] <= 2.0) & (x["x3"] <= 2.8) & (x["x2"] < -2.5)]) == {"non-finite output"}
    assert set(status[~failed]) == {"ok"}

    # the statistics are those of the successful runs alone
    y_ok = _ishigami(x["x1"][~failed], x["x2"][~failed], x["x3"][~failed])
    assert float(mc.result.mean()["y"]) == pytest.approx(y_ok.mean(), rel=1e-12)
    assert float(mc.result.std()["y"]) == pytest.approx(y_ok.std(ddof=1), rel=1e-12)

    summary = read_summary(tmp_path / "out")
    assert summary["methods"]["mc"]["failed_runs"] == int(failed.sum())
    assert summary["methods"]["pce"]["failed_runs"] == int(
        _expected_failures(out.methods["pce"].design).sum()
    )
    report = (tmp_path / "out" / "report.md").read_text()
    assert "ValueError: x1 > 2 is out of range" in report and "diverged" in report

    # every failed run is a warning on top of summary.json and of the StudyRun
    n_pce = int(_expected_failures(out.methods["pce"].design).sum())
    assert summary["warnings"] == out.warnings
    mc_line, pce_line = summary["warnings"]
    assert mc_line.startswith(f"mc: {int(failed.sum())} of 200 runs failed; why: ")
    assert "describe only the successful runs" in mc_line
    assert pce_line.startswith(f"pce: {n_pce} of 60 runs failed")
    # allow_failed_runs: the points dropped from the fit are named, with their reasons
    first = int(np.flatnonzero(_expected_failures(out.methods["pce"].design))[0])
    assert f"the expansion was fitted without sample {first} (x1 = " in pce_line


def test_a_pce_whose_design_points_fail_fails_naming_them(plugins, tmp_path):
    """Without allow_failed_runs a PCE never fits silently on the points left."""
    from uqmob.errors import SimulationError

    pce = '\n[[methods]]\nname = "pce"\nkind = "pce"\norder = 2\n'  # SRSM: 20 points, x1 up to 2.7
    study = parse_study(ishigami_study(backend="test-flaky", methods=(pce,)), "srsm.toml")
    design = study.make_methods()["pce"].design(study.methods[0].design_seed(study.seed))
    failed = np.flatnonzero(_expected_failures(design))
    assert failed.size  # the SRSM points reach the failing regions
    with pytest.raises(SimulationError) as info:
        run_study(study, tmp_path / "out", report=False)
    message = str(info.value)
    n = design.sizes["sample"]
    assert f"pce: {failed.size} of {n} design points failed: sample {failed[0]} (x1 = " in message
    assert "allow_failed_runs = true" in message
    error = read_summary(tmp_path / "out")["methods"]["pce"]["error"]
    assert f"{failed.size} of {design.sizes['sample']} design points failed" in error


def test_a_method_with_too_few_successes_fails_the_run(plugins, tmp_path):
    """Every run failing is a failure while running: exit status 1, not a crash."""
    text = ishigami_study(
        backend="test-flaky", methods=('\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 4\n',)
    )
    text = text.replace(
        "lower = -3.141592653589793\nupper = 3.141592653589793", "lower = 2.5\nupper = 3.0", 1
    )
    study = parse_study(text, "all-fail.toml")
    from uqmob.errors import SimulationError

    with pytest.raises(SimulationError, match=r"method .mc.: all 4 runs failed: ValueError: x1 > 2"):
        run_study(study, tmp_path / "out", report=False)


def test_a_method_that_cannot_fit_says_why_its_runs_failed(plugins, tmp_path):
    """Runs that returned outputs but all failed (a status each): the message names the commonest reason."""
    text = ishigami_study(
        backend="test-flaky", methods=('\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 6\n',)
    )
    pi_range = "lower = -3.141592653589793\nupper = 3.141592653589793"
    text = text.replace(pi_range, "lower = 0.0\nupper = 1.0", 1)  # x1: no ValueError
    head, x3 = text.split("[parameters.x3]", 1)
    study = parse_study(
        head + "[parameters.x3]" + x3.replace(pi_range, "lower = 2.85\nupper = 3.1", 1), "d.toml"
    )
    from uqmob.errors import SimulationError

    with pytest.raises(SimulationError) as info:
        run_study(study, tmp_path / "out", report=False)
    message = str(info.value)
    assert "only 0 of 6 runs succeeded" in message and "why: 'diverged' (6 runs)" in message, message
    assert "why: 'diverged' (6 runs)" in read_summary(tmp_path / "out")["methods"]["mc"]["error"]
