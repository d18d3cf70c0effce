"""The result store, summary.json and the report, checked against a backend with known statistics.

``test-drift`` moves along ``x = t (1 + 0.1 a)``, ``y = 0.1 b t`` with ``a, b ~ N(0, 1)``: at
``t = 1`` the position has mean (1, 0), standard deviations 0.1 and 0.1 and no correlation, so
every confidence ellipse is a circle of radius ``0.1 sqrt(-2 ln(1 - P))``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr
from runner_helpers import read_summary, run_cli, write_study

from uqmob.report.markdown import PAPER
from uqmob.runner import finish, load_study_run, run_study
from uqmob.store import ENGINE, read_method_file
from uqmob.study import load_study

DRIFT = """
[study]
name = "drift"
backend = "test-drift"
seed = 5

[scenario]
n_time = 11

[parameters.a]
distribution = "normal"
mean = 0.0
std = 1.0

[parameters.b]
distribution = "normal"
mean = 0.0
std = 1.0

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 200

[[methods]]
name = "pce"
kind = "pce"
order = 2

[analysis]
ellipse_probabilities = [0.68, 0.95]
wheel = "rear_left"
measured_path = "measured.csv"
"""


@pytest.fixture(scope="module")
def drift_run(plugin_site, tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.syspath_prepend(str(plugin_site))
    from uqmob.registry import refresh_backends

    refresh_backends()
    folder = tmp_path_factory.mktemp("drift")
    t = np.linspace(0.0, 1.0, 11)
    # half the points on the mean path, half 0.5 m to the side (far outside every ellipse)
    y = np.where(np.arange(11) % 2 == 0, 0.0, 0.5)
    (folder / "measured.csv").write_text(
        "time,x,y\n" + "".join(f"{a},{a},{b}\n" for a, b in zip(t, y, strict=True))
    )
    study = load_study(write_study(folder, DRIFT))
    run = run_study(study, folder / "out", batch_size=100)
    yield run
    mp.undo()
    refresh_backends()


def test_pce_gives_the_analytic_final_position_and_circles(drift_run):
    summary = read_summary(drift_run.out_dir)
    pce = summary["methods"]["pce"]
    assert pce["final"]["x"]["mean"] == pytest.approx(1.0, abs=1e-12)
    assert pce["final"]["x"]["std"] == pytest.approx(0.1, rel=1e-10)
    assert pce["final"]["y"]["std"] == pytest.approx(0.1, rel=1e-10)
    for e in pce["ellipses"]:
        radius = 0.1 * math.sqrt(-2 * math.log(1 - e["probability"]))
        assert e["semi_major"] == pytest.approx(radius, rel=1e-8)
        assert e["semi_minor"] == pytest.approx(radius, rel=1e-8)
    assert [e["probability"] for e in pce["ellipses"]] == [0.68, 0.95]
    # wheel outputs are mappings by wheel name; slip_ratio = 0.3 + 0.01 a (1 + w)
    slip = pce["final"]["slip_ratio"]
    assert list(slip["std"]) == ["front_left", "front_right", "rear_left", "rear_right"]
    assert [slip["std"][w] for w in slip["std"]] == pytest.approx([0.01, 0.02, 0.03, 0.04], rel=1e-8)
    # Sobol: x depends on a only, y on b only
    assert pce["sobol"]["first"]["x"]["a"] == pytest.approx(1.0, abs=1e-10)
    assert pce["sobol"]["total"]["y"]["a"] == pytest.approx(0.0, abs=1e-10)
    assert pce["loo_error"]["x"] == pytest.approx(0.0, abs=1e-10)
    # Monte Carlo agrees within its sampling error (200 runs: ~5 % on a std)
    mc = summary["methods"]["mc"]
    assert mc["final"]["x"]["std"] == pytest.approx(0.1, rel=0.15)
    assert "sobol" not in mc and "loo_error" not in mc
    assert summary["methods"]["mc"]["runs"] == 200 and pce["runs"] == 12


def test_summary_gives_quantiles_and_the_monte_carlo_numbers_their_uncertainty(drift_run):
    from scipy.stats import norm

    summary = read_summary(drift_run.out_dir)
    mc, pce = summary["methods"]["mc"]["final"]["x"], summary["methods"]["pce"]["final"]["x"]
    # x(t = 1) = 1 + 0.1 a, a ~ N(0, 1): quantiles 1 + 0.1 z_q; the PCE's from 10^5 surrogate draws
    levels = ["0.05", "0.25", "0.5", "0.75", "0.95"]
    assert list(pce["quantiles"]) == levels == list(mc["quantiles"])
    for level in levels:
        assert pce["quantiles"][level] == pytest.approx(1 + 0.1 * norm.ppf(float(level)), abs=0.002)
        interval = mc["quantile_interval_95"][level]
        assert interval[0] <= mc["quantiles"][level] <= interval[1]
    # s / sqrt(n), and the 95 % interval holds the true mean 1 and std 0.1 (seed 5)
    assert mc["mean_standard_error"] == pytest.approx(mc["std"] / math.sqrt(200), rel=1e-12)
    assert mc["mean_interval_95"][0] < 1.0 < mc["mean_interval_95"][1]
    assert mc["std_standard_error"] == pytest.approx(0.1 / math.sqrt(2 * 199), rel=0.2)
    assert mc["std_interval_95"][0] < 0.1 < mc["std_interval_95"][1]
    # a wheel output's intervals are [low, high] by wheel, like its mean
    slip = summary["methods"]["mc"]["final"]["slip_ratio"]
    assert list(slip["mean_interval_95"]) == list(slip["mean"])
    assert all(low <= slip["mean"][w] <= high for w, (low, high) in slip["mean_interval_95"].items())
    # a PCE's moments have no sampling error: no such keys
    assert "mean_standard_error" not in pce and "std_interval_95" not in pce
    for ellipse in summary["methods"]["mc"]["ellipses"]:
        radius = 0.1 * math.sqrt(-2 * math.log(1 - ellipse["probability"]))
        major, minor = ellipse["semi_major_interval_95"], ellipse["semi_minor_interval_95"]
        assert major[0] <= ellipse["semi_major"] <= major[1]
        # a circle's sample axes straddle its radius (the larger eigenvalue of a sample covariance
        # is biased up when the true ones are equal, so each interval alone need not hold it)
        assert minor[0] < radius < major[1]
    assert "semi_major_interval_95" not in summary["methods"]["pce"]["ellipses"][0]


def test_method_file_holds_design_runs_statistics_and_provenance(drift_run):
    path = drift_run.out_dir / "pce.nc"
    design, runs, statistics, attrs = read_method_file(path)
    with xr.open_datatree(path, engine=ENGINE) as tree:
        assert set(tree.children) == {"design", "runs", "statistics"}
    assert set(design.data_vars) == {"a", "b"} and design.sizes["sample"] == 12
    assert runs.sizes["sample"] == 12 and set(np.asarray(runs["status"].values, dtype=str)) == {"ok"}
    np.testing.assert_array_equal(runs["x"].values, drift_run.methods["pce"].runs["x"].values)
    assert any(name.endswith("__sobol_first") for name in statistics.data_vars)
    assert any(name.endswith("__coefficients") for name in statistics.data_vars)
    assert attrs["study_text"] == drift_run.study.text
    assert attrs["seed"] == 5 and attrs["backend"] == "test-drift" and attrs["method"] == "pce"
    assert attrs["wall_time_s"] > 0
    assert {"uqmob", "numpy", "xarray", "chaospy", "backend test-drift"} <= set(attrs["versions"])
    assert "uqmob-runner-testplugins 0.0.1" in attrs["versions"]["backend test-drift"]
    assert not list(drift_run.out_dir.rglob(".tmp-*"))  # atomic writes leave no temporary files


def test_report_has_every_section_for_a_rover_like_backend(drift_run):
    out = drift_run.out_dir
    report = (out / "report.md").read_text()
    for heading in ("Table III", "Table IV", "Final position", "Figs. 6-7", "Measured path", "Sobol"):
        assert heading in report
    assert "omitted" not in report
    assert report.count(PAPER) == 1 and report.index(PAPER) < report.index("Table III")
    for png in ("paths.png", "final_position.png", "distribution.png", "sobol_pce.png"):
        assert (out / "figures" / png).stat().st_size > 10_000
        assert (out / "figures" / png).with_suffix(".pdf").stat().st_size > 5_000
    # the reference's own uncertainty next to each method's distance to it
    position = (out / "tables" / "final_position.csv").read_text().splitlines()
    assert "distance to mc [m],mc mean s.e. [m],own mean s.e. [m]" in position[0]
    mc_row = dict(zip(position[0].split(","), position[1].split(","), strict=True))
    # sqrt((s_x^2 + s_y^2) / n) with s_x = s_y = 0.1 at t = 1 and n = 200: 0.01
    assert float(mc_row["mc mean s.e. [m]"]) == pytest.approx(0.1 * math.sqrt(2 / 200), rel=0.15)
    table_iv = (out / "tables" / "orientation_slip.csv").read_text()
    assert "Slip ratio (rear_left)" in table_iv
    # 2 sigma of the rear-left slip ratio, 0.01 * a * 3: 0.06
    row = next(line for line in table_iv.splitlines() if line.startswith("Slip ratio"))
    assert float(row.split(",")[-1]) == pytest.approx(0.06, rel=1e-8)


def test_measured_path_coverage_counts_points_inside(drift_run):
    coverage = (drift_run.out_dir / "tables" / "measured_coverage.csv").read_text().splitlines()
    header = coverage[0].split(",")
    pce = dict(zip(header, next(r for r in coverage if r.startswith("pce")).split(","), strict=True))
    # the 6 points on the mean path are inside (t = 0 included: a zero-size ellipse holding its centre)
    assert float(pce["inside 0.68 ellipse"]) == pytest.approx(6 / 11)
    assert float(pce["inside 0.95 ellipse"]) == pytest.approx(6 / 11)


@pytest.mark.slow
def test_report_command_regenerates_the_same_summary(drift_run, plugin_site):
    out = drift_run.out_dir
    before = (out / "summary.json").read_text()
    (out / "report.md").unlink()
    result = run_cli("report", out)  # no plugin on the path: the report needs no backend
    assert result.returncode == 0, result.stderr
    assert (out / "summary.json").read_text() == before
    assert "Table IV" in (out / "report.md").read_text()


def test_report_for_a_backend_without_position_leaves_the_rover_sections_out(tmp_path):
    from runner_helpers import ishigami_study

    study = load_study(
        write_study(tmp_path, ishigami_study(methods=('\n[[methods]]\nname = "pce"\nkind = "pce"\n',)))
    )
    run = run_study(study, tmp_path / "out")
    report = (tmp_path / "out" / "report.md").read_text()
    for rover_only in ("Table IV", "Paths", "Final position", "omitted", "ellipse", "Figs.", "wheel"):
        assert rover_only not in report
    assert not (tmp_path / "out" / "tables" / "final_position.csv").exists()
    assert "sobol_pce.png" in report and "distribution.png" in report
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "ellipses" not in summary["methods"]["pce"]
    # and it regenerates from the store alone
    again = load_study_run(tmp_path / "out")
    finish(again)
    assert json.loads((tmp_path / "out" / "summary.json").read_text()) == summary
    assert again.methods["pce"].n_runs == run.methods["pce"].n_runs == 20


def test_measured_points_without_time_are_matched_to_the_nearest_mean_path_point():
    import pandas as pd

    from uqmob.report.tables import _matching_steps, inside_ellipses

    t = np.linspace(0.0, 1.0, 5)
    ellipses = xr.Dataset(
        {
            "center_x": (("probability", "time"), [t]),
            "center_y": (("probability", "time"), [0 * t]),
            "semi_major": (("probability", "time"), [0.1 + 0 * t]),
            "semi_minor": (("probability", "time"), [0.05 + 0 * t]),
            "angle_deg": (("probability", "time"), [0 * t]),
        },
        coords={"probability": [0.95], "time": t},
    )
    measured = pd.DataFrame({"x": [0.74, 0.26, 1.0], "y": [0.0, 0.04, 0.2]})
    steps = _matching_steps(measured, ellipses)
    assert steps.tolist() == [3, 1, 4]
    e = ellipses.sel(probability=0.95).isel(time=xr.DataArray(steps, dims="n")).transpose("n", ...)
    assert inside_ellipses(measured[["x", "y"]].to_numpy(), e).tolist() == [True, True, False]
