"""Hazard probabilities against exact ones: a Gaussian straight-line drive and a half-plane obstacle.

The path is ``x(t) = v t``, ``y(t) = b xi t`` with ``xi`` standard normal. Against the half-plane
``y > y0`` the hazard has happened by ``t`` exactly when ``b xi t > y0`` (``y`` grows monotonically in
``t`` for ``xi > 0``), so the first-passage probability is ``Phi(-y0 / (b t))`` at every time: the
expected values come from the normal CDF, not from the code under test. The model is a
third-party-style backend (``function_backend``) registered for the runner like anyone else's.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from uqmob.backend import OutputInfo, ParameterInfo, function_backend
from uqmob.hazards import estimate_hazards, parse_hazards
from uqmob.hazards.estimate import sample_surrogate, sobol_standard_points
from uqmob.hazards.intervals import clopper_pearson
from uqmob.hazards.paths import PathSurrogate
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.store import read_method_file

TIMES = np.linspace(0.0, 60.0, 121)
SPEED, SPREAD = 0.1, 0.01  # m/s, and the lateral drift per second per unit xi
Y0 = 0.5  # the half-plane obstacle's edge: P = Phi(-0.5 / 0.6) = 0.20 at 60 s
RARE_Y0 = stats.norm.isf(1e-5) * SPREAD * TIMES[-1]  # P = 1e-5 at 60 s


@function_backend(
    "test-gaussian-line",
    [ParameterInfo("xi", "1", 0.0, "lateral spread of the drive")],
    {"x": OutputInfo("m", ("time",)), "y": OutputInfo("m", ("time",))},
    coords={"time": ("time", TIMES, {"units": "s"})},
)
def GaussianLine(params, scenario):
    """A straight drive along x whose lateral position spreads linearly in time."""
    return {"x": SPEED * TIMES, "y": SPREAD * params["xi"] * TIMES}


SPACE = ParameterSpace.from_mapping({"xi": {"distribution": "normal", "mean": 0.0, "std": 1.0}})


def exact(y0: float) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.where(TIMES > 0, stats.norm.sf(y0 / (SPREAD * np.maximum(TIMES, 1e-300))), 0.0)


def half_plane(y0: float, **extra):
    table = {
        "name": "wall",
        "kind": "obstacle",
        "vertices": [[-1e3, y0], [1e3, y0], [1e3, y0 + 1e3], [-1e3, y0 + 1e3]],
    }
    specs, problems = parse_hazards([{**table, **extra}], "test.toml")
    assert problems == []
    return specs


def simulate(inputs: xr.Dataset) -> xr.Dataset:
    return GaussianLine().simulate(inputs, {})


def fitted(kind: str, **settings):
    method = make_method(kind, SPACE, **settings)
    design = method.design(seed=3)
    runs = simulate(design)
    return method.analyze(design, runs), runs


def test_monte_carlo_interval_holds_the_exact_probability_at_every_time():
    result, runs = fitted("monte-carlo", samples=400)
    report = estimate_hazards(half_plane(Y0), result, runs)
    estimate = report.best("wall")
    assert estimate.estimator == "fraction of runs" and estimate.model_runs == 400
    low, high = estimate.interval_over_time[:, 0], estimate.interval_over_time[:, 1]
    p = exact(Y0)
    assert low[-1] <= p[-1] <= high[-1]
    # the interval is a real one: a few percent wide at the end, not [0, 1]
    assert 0.05 < high[-1] - low[-1] < 0.1
    # every time at once: the 95 % intervals made simultaneous (Bonferroni over the 121 steps)
    counts = np.rint(estimate.over_time * 400).astype(int)
    band = clopper_pearson(counts, 400, level=1 - 0.05 / len(TIMES))
    assert np.all((band[:, 0] <= p) & (p <= band[:, 1])), np.flatnonzero((band[:, 0] > p) | (p > band[:, 1]))
    # and the pointwise ones miss rarely (each covers 95 %)
    assert np.mean((low <= p) & (p <= high)) > 0.9
    # "any" of one hazard is that hazard
    assert np.array_equal(report.best("any").over_time, estimate.over_time)


def test_pce_surrogate_probability_to_1e_3_relative_and_the_check_changes_nothing():
    result, runs = fitted("pce", order=1)
    report = estimate_hazards(half_plane(Y0), result, runs, simulate=simulate, surrogate_samples=2**17)
    p = exact(Y0)
    for estimator in ("surrogate", "surrogate-check"):
        estimate = report.estimates["wall"][estimator]
        n = estimate.details["samples"]
        assert n == 2**17
        error = np.abs(estimate.over_time - p)
        assert np.all(error <= 1e-3 * p + 4.0 / n), float(np.max(error / np.maximum(p, 1e-12)))
    check = report.best("wall")
    # the model is linear, so an order-1 surrogate is exact: no rerun sample changes sides
    assert check.estimator == "surrogate-check"
    assert check.details["reruns"] == 20 and check.details["changed_sides"] == 0
    assert check.details["band_covers_error"] is True
    assert check.model_runs == runs.sizes["sample"] + 20


def test_ellipse_estimate_is_the_exact_probability_for_a_straight_drive():
    result, runs = fitted("pce", order=1)
    report = estimate_hazards(half_plane(Y0), result, runs, surrogate_samples=2**12)
    assert np.max(np.abs(report.ellipse["wall"] - exact(Y0))) < 2e-3
    assert report.estimates["wall"]["ellipse"].probability == pytest.approx(exact(Y0)[-1], abs=2e-3)


def test_surrogate_check_corrects_a_wrong_surrogate():
    """An order-1 PCE of a drive with a quadratic term misjudges samples near the wall; rerunning the
    true model at the samples nearest the boundary gives exactly the true model's count on the same
    samples once the rerun band covers the surrogate's error (Li & Xiu's condition)."""

    def curved(inputs: xr.Dataset) -> xr.Dataset:
        out = simulate(inputs)
        xi = inputs["xi"].values[:, None]
        return out.assign(y=out["y"] + 0.001 * (xi**2 - 1) * TIMES)

    method = make_method("pce", SPACE, order=1)
    design = method.design(seed=3)
    runs = curved(design)
    result = method.analyze(design, runs)
    n = 2**14
    specs = half_plane(Y0, surrogate_check_runs=1500)
    report = estimate_hazards(specs, result, runs, simulate=curved, surrogate_samples=n)
    # the true model on the very same points: y(60) = 0.6 xi + 0.06 (xi^2 - 1), y grows with t
    xi = sobol_standard_points(SPACE, n, seed=0)[0]
    true_count = int(np.count_nonzero(0.6 * xi + 0.06 * (xi**2 - 1) > Y0))
    surrogate = report.estimates["wall"]["surrogate"]
    corrected = report.best("wall")
    assert surrogate.details["events"] != true_count  # the surrogate alone is wrong
    assert corrected.details["changed_sides"] > 0
    assert corrected.details["band_covers_error"] is True
    assert corrected.details["events"] == true_count
    # with too few reruns the check says so instead of claiming a correction
    few = estimate_hazards(
        half_plane(Y0, surrogate_check_runs=50), result, runs, simulate=curved, surrogate_samples=n
    )
    assert few.best("wall").details["band_covers_error"] is False


def test_rare_event_subset_simulation_within_three_of_its_cov_where_crude_mc_sees_nothing():
    result, runs = fitted("pce", order=1)
    specs = half_plane(RARE_Y0, rare_event="both")
    report = estimate_hazards(specs, result, runs, surrogate_samples=2**12, seed=5)
    p = exact(RARE_Y0)[-1]
    assert p == pytest.approx(1e-5, rel=1e-6)
    subset = report.estimates["wall"]["subset-simulation"]
    assert report.chosen["wall"] == "subset-simulation"
    assert 0 < subset.cov < 0.5
    assert abs(subset.probability - p) < 3 * subset.cov * p
    # crude Monte Carlo of the true model with the same budget of evaluations sees no event
    rng = np.random.default_rng(11)
    xi = rng.standard_normal(subset.surrogate_evaluations)
    assert subset.surrogate_evaluations < 20_000
    assert int(np.count_nonzero(SPREAD * xi * TIMES[-1] > RARE_Y0)) == 0
    # FORM is exact for this linear limit state; its design point is on the wall at 60 s
    form = report.estimates["wall"]["form"]
    assert form.probability == pytest.approx(p, rel=1e-4)
    assert form.details["design_point"]["xi"] == pytest.approx(RARE_Y0 / (SPREAD * TIMES[-1]), rel=1e-5)


def test_surrogate_sampling_is_chunked_without_changing_the_counts():
    result, _ = fitted("pce", order=1)
    specs = half_plane(Y0)
    paths = PathSurrogate(result, ["x", "y"])
    whole = sample_surrogate([s.hazard for s in specs], paths, 2**12, seed=1)
    from uqmob.hazards import paths as paths_module

    original = paths_module.CHUNK_BYTES
    try:
        paths_module.CHUNK_BYTES = 8 * 2 * 121 * 7  # seven points per chunk
        chunked = sample_surrogate(
            [s.hazard for s in specs], PathSurrogate(result, ["x", "y"]), 2**12, seed=1
        )
    finally:
        paths_module.CHUNK_BYTES = original
    assert np.array_equal(whole.counts["wall"], chunked.counts["wall"])
    assert np.allclose(whole.margin["wall"], chunked.margin["wall"])


@pytest.mark.slow
def test_runner_writes_hazards_to_summary_and_netcdf(tmp_path):
    from uqmob.registry import register_backend, unregister_backend
    from uqmob.runner import run_study
    from uqmob.study import parse_study

    register_backend(GaussianLine)
    try:
        study = parse_study(
            f"""
[study]
name = "line"
backend = "test-gaussian-line"
seed = 1
[parameters.xi]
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
order = 1
[[hazards]]
name = "wall"
kind = "obstacle"
vertices = [[-1000.0, {Y0}], [1000.0, {Y0}], [1000.0, 1000.0], [-1000.0, 1000.0]]
[[hazards]]
name = "crashed"
kind = "failed"
""",
            "line.toml",
        )
        run_study(study, tmp_path, report=False)
    finally:
        unregister_backend("test-gaussian-line")
    summary = json.loads((tmp_path / "summary.json").read_text())
    p = exact(Y0)[-1]
    for method in ("mc", "pce"):
        hazards = summary["methods"][method]["hazards"]
        assert set(hazards) == {"wall", "crashed", "any"}
        wall = hazards["wall"]
        low, high = wall["interval_95"]
        assert low <= p <= high
        assert {"probability", "estimator", "model_runs", "surrogate_evaluations"} <= set(wall)
        assert hazards["crashed"]["probability"] == 0.0
    assert summary["methods"]["pce"]["hazards"]["wall"]["estimator"] == "surrogate-check"
    assert summary["methods"]["pce"]["hazards"]["wall"]["model_runs"] == 4 + 20
    _, _, statistics, _ = read_method_file(tmp_path / "pce.nc")
    series = statistics["hazard_probability"].sel(hazard="wall").values
    assert np.max(np.abs(series - exact(Y0))) < 1e-3
    # the straight drive is where the paper's ellipse reading is exact: no gap to the sampled paths
    ellipse = summary["methods"]["pce"]["hazards"]["wall"]["estimates"]["ellipse"]
    assert ellipse["largest_gap_over_time"] < 2e-3
    # `uqmob report` rebuilds the summary from the store alone: the hazards come back from the netCDF
    from uqmob.runner import load_study_run
    from uqmob.summary import summarize

    register_backend(GaussianLine)
    try:
        rebuilt = summarize(load_study_run(tmp_path))
    finally:
        unregister_backend("test-gaussian-line")
    assert rebuilt["methods"]["pce"]["hazards"] == summary["methods"]["pce"]["hazards"]
