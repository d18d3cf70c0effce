"""Sampling-based Sobol indices (Saltelli's design): coverage of the bootstrap intervals, their
shrinking like 1/sqrt(N), failed runs, and the study's summary.json."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from toolbox_cases import ishigami_outputs, ishigami_space

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.runner import run_study
from uqmob.study import parse_study
from uqmob_analytic.functions import ishigami_statistics

EXACT = ishigami_statistics()


def _ishigami_result(n: int, seed: int, **settings):
    method = make_method("sobol-sampling", ishigami_space(), samples=n, **settings)
    design = method.design(seed=seed)
    return method.analyze(design, ishigami_outputs(design))


def test_analytic_indices_inside_the_95_intervals_in_9_of_10_seeds():
    covered = []
    for seed in range(10):
        first, total = _ishigami_result(4096, seed, bootstrap=300).sobol_interval_95()
        inside = []
        for ds, exact in ((first, EXACT.first), (total, EXACT.total)):
            low, high = ds["y"].sel(bound="lower").values, ds["y"].sel(bound="upper").values
            inside.append(np.all((low <= exact) & (exact <= high)))
        covered.append(all(inside))
    assert sum(covered) >= 9, covered


def test_interval_width_shrinks_like_one_over_sqrt_n():
    widths = {}
    for n in (512, 8192):
        w = []
        for seed in range(3):
            _, total = _ishigami_result(n, seed, bootstrap=200, design="monte-carlo").sobol_interval_95()
            w.append(float((total["y"].sel(bound="upper") - total["y"].sel(bound="lower")).mean()))
        widths[n] = np.mean(w)
    ratio = widths[512] / widths[8192]  # sqrt(16) = 4
    assert 3.0 < ratio < 5.3, widths


def test_point_estimates_converge_to_the_analytic_indices():
    result = _ishigami_result(8192, 0, bootstrap=0)
    np.testing.assert_allclose(result.sobol_first()["y"].values, EXACT.first, atol=0.02)
    np.testing.assert_allclose(result.sobol_total()["y"].values, EXACT.total, atol=0.02)
    assert float(result.mean()["y"]) == pytest.approx(EXACT.mean, abs=0.05)  # from A and B only
    assert result.n_runs == 8192 * 5


def test_rows_with_a_failed_run_are_left_out():
    method = make_method("sobol-sampling", ishigami_space(), samples=256, bootstrap=0)
    design = method.design(seed=0)
    outputs = ishigami_outputs(design)
    status = np.full(design.sizes["sample"], "ok", dtype=object)
    status[[3, 256 + 10, 2 * 256 + 7]] = "diverged"  # rows 3 (A), 10 (B) and 7 (AB_x1)
    result = method.analyze(design, outputs.assign(status=("sample", status)))
    assert result.n_failed == 3 and result.n_rows == 253
    assert result.samples.sizes["sample"] == 2 * 256 - 2


def test_estimators_are_per_time_step():
    method = make_method("sobol-sampling", ishigami_space(), samples=1024, bootstrap=0)
    design = method.design(seed=3)
    y = ishigami_outputs(design)["y"]
    t = xr.DataArray([0.0, 1.0, 2.0], dims="time")
    z = (y * t + design["x2"]).assign_attrs(units="1")  # only x2 at t = 0
    result = method.analyze(design, xr.Dataset({"z": z}))
    total = result.sobol_total()["z"]
    at_start = total.isel(time=0).values
    assert at_start[0] == at_start[2] == 0.0  # x1, x3 exactly: f(A) = f(AB_i) when z ignores x_i
    assert at_start[1] == pytest.approx(1.0, abs=0.05)
    assert total.dims == ("parameter", "time")


STUDY = """
[study]
name = "saltelli"
backend = "ishigami"
seed = 2
[scenario]
n_time = 3
[parameters.x1]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
[parameters.x2]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
[parameters.x3]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
[[methods]]
name = "saltelli"
kind = "sobol-sampling"
samples = 128
bootstrap = 100
[[methods]]
name = "pce"
kind = "pce"
order = 4
design = "sobol"
samples = 64
sobol_bootstrap = 50
[analysis]
outputs = ["y"]
"""


@pytest.mark.slow  # a whole study with its report (figures)
def test_summary_json_and_report_have_sobol_intervals_and_interactions(tmp_path):
    run_study(parse_study(STUDY), tmp_path, report=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    for name in ("saltelli", "pce"):
        entry = summary["methods"][name]
        for key in ("first", "total"):
            point = entry["sobol"][key]["y"]
            interval = entry["sobol_interval_95"][key]["y"]
            assert point.keys() == interval.keys() == {"x1", "x2", "x3"}
            assert all(len(interval[p]) == 2 and interval[p][0] <= interval[p][1] for p in point)
    assert summary["methods"]["saltelli"]["runs"] == 128 * 5
    assert set(summary["methods"]["pce"]["sobol_second"]["y"]) == {"x1", "x2", "x3"}
    report = (tmp_path / "report.md").read_text()
    assert "## Sobol indices with 95 % intervals" in report and "| saltelli | y | x3 |" in report
    assert "![Interactions of pce](figures/interactions_pce.png)" in report
    assert (tmp_path / "figures" / "interactions_pce.png").stat().st_size > 1000


def _plain_centred_intervals(y: np.ndarray, d: int, n_boot: int, seed: int = 0):
    """An independent plain-numpy Saltelli 2010 / Jansen bootstrap, written out per resample and
    per parameter: resample k takes rows ``rng.integers(0, N, N)`` of ``default_rng(seed)`` (the
    documented resampling), centres by the resample's mean of f(A) and f(B), percentiles 2.5/97.5."""
    n = y.size // (d + 2)
    blocks = y.reshape(d + 2, n)
    rng = np.random.default_rng(seed)
    first = np.empty((n_boot, d))
    total = np.empty((n_boot, d))
    for k in range(n_boot):
        rows = rng.integers(0, n, n)
        fa, fb = blocks[0][rows], blocks[1][rows]
        m = np.mean(np.concatenate([fa, fb]))
        v = np.var(np.concatenate([fa, fb]), ddof=1)
        for i in range(d):
            fab = blocks[2 + i][rows]
            first[k, i] = np.mean((fb - m) * ((fab - m) - (fa - m))) / v
            total[k, i] = 0.5 * np.mean((fa - fab) ** 2) / v
    return (np.percentile(first, [2.5, 97.5], axis=0), np.percentile(total, [2.5, 97.5], axis=0))


def _bounds(ds: xr.Dataset, name: str = "y") -> np.ndarray:
    return ds[name].transpose("bound", "parameter").values


def test_an_offset_leaves_indices_and_intervals_unchanged():
    # y = offset + 2 a + b, a and b uniform: S_a = S_Ta = 0.8, S_b = S_Tb = 0.2 (closed form)
    u = {"distribution": "uniform", "lower": 0.0, "upper": 1.0}
    space = ParameterSpace.from_mapping({"a": u, "b": u})
    method = make_method("sobol-sampling", space, samples=4096, design="monte-carlo", bootstrap=200)
    design = method.design(seed=4)
    results = {}
    for offset in (0.0, 1e3):
        y = (offset + 2 * design["a"] + design["b"]).assign_attrs(units="m")
        results[offset] = method.analyze(design, xr.Dataset({"y": y}))
    plain, shifted = results[0.0], results[1e3]
    for get in (lambda r: r.sobol_first(), lambda r: r.sobol_total()):
        np.testing.assert_allclose(get(shifted)["y"].values, get(plain)["y"].values, rtol=0, atol=1e-9)
        np.testing.assert_allclose(get(shifted)["y"].values, [0.8, 0.2], atol=0.05)
    for ds_plain, ds_shifted in zip(plain.sobol_interval_95(), shifted.sobol_interval_95(), strict=True):
        np.testing.assert_allclose(_bounds(ds_shifted), _bounds(ds_plain), rtol=0, atol=1e-9)
        width = _bounds(ds_shifted)[1] - _bounds(ds_shifted)[0]
        assert np.all(width < 0.1), width  # 0.18 wide uncentred at offset 0, 114 at offset 1000
        assert np.all((_bounds(ds_shifted)[0] <= [0.8, 0.2]) & ([0.8, 0.2] <= _bounds(ds_shifted)[1]))


def test_ishigami_intervals_are_those_of_an_independent_centred_estimator():
    method = make_method("sobol-sampling", ishigami_space(), samples=1024, bootstrap=200)
    design = method.design(seed=6)
    outputs = ishigami_outputs(design)
    first, total = method.analyze(design, outputs).sobol_interval_95()
    shifted_first, shifted_total = method.analyze(design, outputs + 1e3).sobol_interval_95()
    ref_first, ref_total = _plain_centred_intervals(outputs["y"].values, 3, 200)
    for ds, shifted, ref, exact in (
        (first, shifted_first, ref_first, EXACT.first),
        (total, shifted_total, ref_total, EXACT.total),
    ):
        np.testing.assert_allclose(_bounds(ds), ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(_bounds(shifted), ref, rtol=0, atol=1e-9)
        assert np.all((_bounds(ds)[0] <= exact) & (exact <= _bounds(ds)[1]))
