"""What report.md and compare.md tell a reader: the surrogate's quality, what was simulated, what differs.

The studies run the real runner on the Ishigami function (``y = sin x1 + a sin^2 x2 + b x3^4 sin x1``),
whose PCE is known to need a high degree: an order-1 expansion on 8 runs predicts left-out runs
worse than the mean, an order-9 one on 400 runs is accurate to a fraction of a percent.
"""

from __future__ import annotations

import csv
import json
import math
import sys

import numpy as np
import pytest
from conftest import PLUGIN
from runner_helpers import ISHIGAMI_PARAMETERS, read_summary, run_cli, write_study

from uqmob.registry import refresh_backends
from uqmob.report.compare import write_comparison
from uqmob.report.markdown import PAPER
from uqmob.report.tables import LOO_LIMIT
from uqmob.runner import finish, load_study_run, run_study
from uqmob.store import method_path, read_method_file
from uqmob.study import load_study

PI = "3.141592653589793"


def pce(name: str, order: int, samples: int) -> str:
    return (
        f'\n[[methods]]\nname = "{name}"\nkind = "pce"\norder = {order}\nsamples = {samples}\n'
        'design = "latin-hypercube"\n'
    )


QUALITY = f"""
[study]
name = "quality"
backend = "ishigami"
seed = 3

[scenario]
a = 5.0
n_time = 3

[parameters.x1]
distribution = "uniform"
lower = -{PI}
upper = {PI}

[parameters.x2]
distribution = "uniform"
lower = -{PI}
upper = {PI}

[parameters.x3]
distribution = "uniform"
lower = -{PI}
upper = {PI}

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 50
{pce("poor", 1, 8)}{pce("middling", 4, 120)}{pce("good", 9, 400)}"""


@pytest.fixture(scope="module")
def quality_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("quality")
    return run_study(load_study(write_study(folder, QUALITY)), folder / "out")


def report_of(run) -> str:
    return (run.out_dir / "report.md").read_text()


def quality_rows(run) -> list[dict[str, str]]:
    with open(run.out_dir / "tables" / "surrogate_quality.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def warning_lines(report: str) -> list[str]:
    return [line for line in report.splitlines() if "**Warning:**" in line]


def test_loo_errors_in_the_report_are_the_stored_ones(quality_run):
    summary = read_summary(quality_run.out_dir)
    rows = quality_rows(quality_run)
    assert {r["method"] for r in rows} == {"poor", "middling", "good"}  # Monte Carlo has no surrogate
    report = report_of(quality_run)
    for row in rows:
        stored = summary["methods"][row["method"]]["loo_error"][row["output"]]
        _, _, statistics, _ = read_method_file(method_path(quality_run.out_dir, row["method"]))
        in_file = statistics[f"{row['output']}__loo_error"].values.ravel()[-1]
        assert float(row["LOO error"]) == pytest.approx(stored, rel=1e-12)
        assert stored == pytest.approx(float(in_file), rel=1e-12)
        assert f"| {row['method']} | {row['output']} | {stored:.4g} |" in report
    by_method = {r["method"]: float(r["LOO error"]) for r in rows if r["output"] == "y"}
    # the Ishigami function needs degree ~8: degree 1 on 8 runs is worse than the mean
    assert by_method["poor"] > 1 and LOO_LIMIT < by_method["middling"] < 1 and by_method["good"] < 0.01


def test_a_poor_pce_is_warned_about_and_a_good_one_is_not(quality_run):
    report = report_of(quality_run)
    warnings = warning_lines(report)
    # each warning is printed once, at the top, and judged at the last time step (as the tables)
    assert len(warnings) == 2
    assert report.index(warnings[0]) < report.index("## Study")
    poor, middling = warnings[:2]
    assert "`poor`" in poor and "`middling`" in middling and not [w for w in warnings if "`good`" in w]
    last = {(r["method"], r["output"]): float(r["LOO error"]) for r in quality_rows(quality_run)}
    for output in ("y_t", "y"):
        assert f"{output} {last[('poor', output)]:.3g}" in poor
        assert f"{output} {last[('middling', output)]:.3g}" in middling
    assert "worse than the output's mean" in poor and "unreliable" in poor
    assert "misses over 10% of their variance" in middling and "unreliable" in middling
    assert "worse than" not in middling


def test_a_study_of_good_pces_has_no_warning(tmp_path):
    text = QUALITY.split("[[methods]]")[0] + pce("good", 9, 400)
    run = run_study(load_study(write_study(tmp_path, text)), tmp_path / "out")
    assert warning_lines(report_of(run)) == []
    assert all(float(r["LOO error"]) < LOO_LIMIT for r in quality_rows(run))


def test_the_sobol_table_carries_each_pce_s_loo_error(quality_run):
    with open(quality_run.out_dir / "tables" / "sobol.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    loo = {(r["method"], r["output"]): r["LOO error"] for r in quality_rows(quality_run)}
    assert {(r["method"], r["output"]) for r in rows} == set(loo)
    for row in rows:
        assert row["LOO error of the PCE"] == loo[(row["method"], row["output"])]


def test_kept_terms_are_integers_and_count_the_full_basis(quality_run):
    text = (quality_run.out_dir / "summary.json").read_text()
    summary = json.loads(text)
    for name, order in (("poor", 1), ("middling", 4), ("good", 9)):
        entry = summary["methods"][name]
        # least squares at a fixed total degree keeps every term: C(3 + p, p) in 3 dimensions
        expected = math.comb(3 + order, order)
        assert entry["candidate_terms"] == expected
        for count in entry["kept_terms"].values():
            assert type(count) is int and count == expected
    assert '"kept_terms": {\n        "y_t": 220,' in text


def test_study_section_records_backend_scenario_parameters_and_methods(quality_run):
    report = report_of(quality_run)
    study = report[report.index("## Study") : report.index("## Runs and computation time")]
    assert "- backend: `ishigami`; options as given: (none)" in study
    assert "- scenario as given: a = 5.0, n_time = 3" in study
    assert "- scenario defaults filled in by the backend: b = 0.1" in study  # the backend's default
    assert f"| x1 | uniform | lower = -{PI}, upper = {PI} | rad |" in study
    assert f"| x2 | uniform | lower = -{PI}, upper = {PI} | rad |" in study
    assert f"| x3 | uniform | lower = -{PI}, upper = {PI} | rad |" in study
    assert '| poor | pce | 8 | order = 1, samples = 8, design = "latin-hypercube" |' in study
    assert "| mc | monte-carlo | 50 | samples = 50 |" in study
    # an Ishigami study has none of the paper's rover tables: no paper numbering, no rover notes
    assert PAPER not in report and "Table III" not in report and "Kewlani" in PAPER
    assert "## Runs and computation time" in report


def test_report_rebuilt_from_the_store_is_the_same(quality_run):
    before = report_of(quality_run)
    again = load_study_run(quality_run.out_dir)
    finish(again)
    strip = [line for line in before.splitlines() if "wall time" not in line and "|" not in line]
    after = [line for line in report_of(again).splitlines() if "wall time" not in line and "|" not in line]
    assert after == strip  # text and warnings; the tables differ only by this invocation's wall time
    assert warning_lines(report_of(again)) == warning_lines(before)


SLOW = (
    """
[study]
name = "slow"
backend = "test-slow"
seed = 2

[backend]
sleep_s = 0.0

[scenario]
a = 6.0
"""
    + ISHIGAMI_PARAMETERS
    + '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 20\n'
)


@pytest.mark.slow
def test_study_section_without_the_backend_keeps_what_was_given(plugin_site, tmp_path, monkeypatch):
    # the test backends on this process's path only, not on the report subprocess's
    monkeypatch.syspath_prepend(str(plugin_site))
    refresh_backends()
    try:
        run = run_study(load_study(write_study(tmp_path, SLOW)), tmp_path / "out")
    finally:
        monkeypatch.undo()
        refresh_backends()
        for name in [m for m in sys.modules if m.startswith(PLUGIN)]:
            del sys.modules[name]
    assert "- backend: `test-slow`; options as given: sleep_s = 0.0" in report_of(run)
    assert "- scenario defaults filled in by the backend: b = 0.1, n_time = 5" in report_of(run)
    result = run_cli("report", run.out_dir)
    assert result.returncode == 0, result.stderr
    report = report_of(run)
    assert "- backend: `test-slow`; options as given: sleep_s = 0.0" in report
    assert "- scenario as given: a = 6.0" in report
    assert "backend defaults not shown" in report and "b = 0.1" not in report
    assert "| x1 | uniform |" in report


def compare_study(name: str, scenario: str, std: float = 1.0) -> str:
    """Only x2 uncertain (x1 = x3 = 0): ``y = a sin^2 x2``, so ``a`` scales every run."""
    return (
        f'[study]\nname = "{name}"\nbackend = "ishigami"\nseed = 4\n\n[scenario]\n{scenario}\n'
        f'\n[parameters.x2]\ndistribution = "normal"\nmean = 0.0\nstd = {std}\n'
        '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 30\n'
    )


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    texts = {
        "a7": compare_study("a7", "a = 7.0"),
        "a5": compare_study("a5", "a = 5.0"),
        "default": compare_study("default", "n_time = 5"),  # a left to its default, 7
        "wide": compare_study("wide", "a = 7.0", std=2.0),
    }
    outs = {}
    for name, text in texts.items():
        study = load_study(write_study(folder, text, f"{name}.toml"))
        outs[name] = run_study(study, folder / name, report=False).out_dir
    return folder, outs


def comparison(folder, a, b) -> str:
    out = folder / f"cmp-{a.name}-{b.name}"
    return write_comparison([a, b], out).read_text()


def test_compare_names_the_scenario_key_that_differs(compared):
    folder, outs = compared
    text = comparison(folder, outs["a7"], outs["a5"])
    top = text[: text.index("## Final statistics")]
    assert f"| what | key | {outs['a7']} | {outs['a5']} |" in top
    assert "| scenario | a | 7.0 | 5.0 |" in top
    assert top.count("| scenario |") == 1 and "like-for-like" not in top
    # the same design: every run of a = 7 is 7/5 of the run of a = 5, and so is the mean
    means = [read_summary(outs[n])["methods"]["mc"]["final"]["y"]["mean"] for n in ("a7", "a5")]
    assert means[0] / means[1] == pytest.approx(7 / 5, rel=1e-12)


def test_compare_names_a_parameter_definition_that_differs(compared):
    folder, outs = compared
    text = comparison(folder, outs["a7"], outs["wide"])
    row = "| parameter | x2 | normal(mean = 0.0, std = 1.0) [rad] | normal(mean = 0.0, std = 2.0) [rad] |"
    assert row in text
    assert "| scenario |" not in text


def test_compare_of_identical_studies_says_they_match(compared):
    folder, outs = compared
    for a, b in ((outs["a7"], outs["a7"]), (outs["a7"], outs["default"])):
        text = comparison(folder, a, b)
        top = text[: text.index("## Final statistics")]
        assert "a like-for-like comparison" in top and "| what | key |" not in top
        assert "as the backends use them, defaults filled in" in top
    # a = 7 given or left to its default is the same run: the designs and results are identical
    a7, default = (read_summary(outs[n])["methods"]["mc"]["final"] for n in ("a7", "default"))
    np.testing.assert_equal(a7, default)


def test_the_warning_reads_the_last_time_step_not_an_early_spike():
    """Where an output hardly varies (a traverse's start) its relative LOO error can spike: no warning."""
    from types import SimpleNamespace

    import numpy as np
    import xarray as xr

    from uqmob.report.tables import surrogate_warnings

    def result(loo_over_time):
        time = np.arange(len(loo_over_time), dtype=float)
        return SimpleNamespace(
            loo_error=lambda: xr.Dataset({"y": ("time", np.asarray(loo_over_time))}, coords={"time": time}),
            kept_terms=lambda: xr.Dataset(
                {"y": ("term", np.ones(4, dtype=bool))}, attrs={"n_candidates": 10}
            ),
            degree=lambda: {"y": 3},
        )

    def study_run(**methods):
        runs = {
            name: SimpleNamespace(result=result(loo), n_runs=20, failed_runs=0)
            for name, loo in methods.items()
        }
        return SimpleNamespace(methods=runs)

    assert surrogate_warnings(study_run(spiky=[5.0, 0.8, 0.01])) == []
    (warning,) = surrogate_warnings(study_run(spiky=[5.0, 0.8, 0.01], poor_at_end=[0.01, 0.02, 0.5]))
    assert "`poor_at_end`" in warning and "at the last time step y 0.5" in warning
