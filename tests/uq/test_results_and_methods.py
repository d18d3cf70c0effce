"""The one results API: failed runs, method settings, unsupported queries, storage, memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from uqmob.errors import SimulationError, UserInputError
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.results import SampleResult, UnsupportedQuery

SPACE = ParameterSpace.from_mapping(
    {
        "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0, "units": "Pa"},
        "friction_angle": {"distribution": "normal", "mean": 30.0, "std": 3.0, "units": "deg"},
    }
)


def _rover_like(design: xr.Dataset, n_time: int = 6) -> xr.Dataset:
    """x, y paths linear in the standardised inputs (so PCE is exact), with a status."""
    c = (design["cohesion"].values[:, None] - 8000.0) / 1000.0
    phi = (design["friction_angle"].values[:, None] - 30.0) / 3.0
    t = np.linspace(0.0, 5.0, n_time)[None, :]
    n = design.sizes["sample"]
    return xr.Dataset(
        {
            "x": (("sample", "time"), t * (1.0 + 0.1 * c + 0.05 * phi), {"units": "m"}),
            "y": (("sample", "time"), t * (0.2 * phi - 0.1 * c), {"units": "m"}),
            "stuck": ("sample", c[:, 0] > 1.0),
            "status": ("sample", np.full(n, "ok", dtype=object)),
        },
        coords={"sample": design["sample"].values, "time": ("time", t[0], {"units": "s"})},
    )


def test_failed_runs_are_dropped_counted_and_the_fit_uses_the_rest() -> None:
    # allow_failed_runs: a PCE refuses failed design points unless told to fit on the rest
    method = make_method("pce", SPACE, order=1, samples=10, design="latin-hypercube", allow_failed_runs=True)
    design = method.design(0)
    outputs = _rover_like(design)
    outputs["status"][[1, 4]] = "diverged"
    outputs["x"][7, 3] = np.nan
    result = method.analyze(design, outputs)
    assert (result.n_runs, result.n_failed) == (10, 3)
    # The model is linear: 7 good runs recover it exactly, the failed ones do not disturb it.
    np.testing.assert_allclose(
        result.std()["x"].values, np.linspace(0, 5, 6) * np.hypot(0.1, 0.05), atol=1e-12
    )
    # Too few left for the basis: a clear SimulationError.
    outputs["status"][:8] = "crashed"
    with pytest.raises(SimulationError, match=r"only 2 of 10 runs succeeded \(8 failed\).*needs at least 3"):
        method.analyze(design, outputs)


def test_outputs_are_aligned_on_the_sample_coordinate() -> None:
    method = make_method("monte-carlo", SPACE, samples=50)
    design = method.design(3)
    outputs = _rover_like(design)
    reordered = outputs.isel(sample=np.random.default_rng(0).permutation(50))
    a, b = method.analyze(design, outputs), method.analyze(design, reordered)
    xr.testing.assert_allclose(a.mean(), b.mean())
    xr.testing.assert_allclose(a.cov("x", "y"), b.cov("x", "y"))
    missing = method.analyze(design, outputs.isel(sample=slice(0, 45)))
    assert missing.n_failed == 5
    foreign = outputs.assign_coords(sample=outputs["sample"].values + 1000)
    with pytest.raises(SimulationError, match="not in the design"):
        method.analyze(design, foreign)


def test_monte_carlo_lhs_and_pce_agree_and_share_one_api() -> None:
    results = {}
    for kind, settings in (
        ("monte-carlo", {"samples": 4000}),
        ("latin-hypercube", {"samples": 4000}),
        ("pce", {}),
    ):
        method = make_method(kind, SPACE, **settings)
        design = method.design(1)
        results[kind] = method.analyze(design, _rover_like(design))
    exact_std_x = 5.0 * np.hypot(0.1, 0.05)
    for kind, result in results.items():
        assert result.kind == kind
        assert set(result.output_names) == {"x", "y", "stuck"}
        assert float(result.std()["x"].isel(time=-1)) == pytest.approx(exact_std_x, rel=0.05), kind
        e = result.ellipses("x", "y", (0.68, 0.95))
        assert e["semi_major"].dims == ("probability", "time") and e["center_x"].attrs["units"] == "m"
        assert result.mean()["x"].attrs["units"] == "m" and result.cov("x", "y").attrs["units"] == "(m)^2"
        q = result.quantile([0.05, 0.5, 0.95])
        assert q["x"].dims == ("quantile", "time")
        # x at the last step is normal: its quantiles are known.
        expected = 5.0 + exact_std_x * stats.norm.ppf([0.05, 0.5, 0.95])
        np.testing.assert_allclose(q["x"].isel(time=-1).values, expected, rtol=0.02)
        assert float(result.probability_above("x", 5.0).isel(time=-1)) == pytest.approx(0.5, abs=0.03)
    pce = results["pce"]
    # P(stuck) = P(c > 1 std) = 1 - Phi(1) exactly. A 4000-run sample estimates it with the binomial
    # standard error sqrt(p (1 - p) / 4000) = 0.0058 (an LHS with no more); the 12-run PCE (a fit of
    # an indicator, measured 0.0159 off) is held to the same 3 standard errors.
    p_stuck = 1.0 - stats.norm.cdf(1.0)
    three_se = 3.0 * np.sqrt(p_stuck * (1.0 - p_stuck) / 4000)
    for kind in ("monte-carlo", "latin-hypercube", "pce"):
        assert float(results[kind].mean()["stuck"]) == pytest.approx(p_stuck, abs=three_se), kind
    with pytest.raises(UnsupportedQuery) as info:
        results["monte-carlo"].sobol_total()
    sobol = "pce and kriging and sobol-sampling"  # the methods with Sobol indices, in every process
    assert str(info.value) == f"the monte-carlo method cannot answer sobol_total(); {sobol} can"
    answered_by = {
        "loo_error": "pce and kriging",
        "sobol_first": sobol,
        "deterministic": "pce and kriging",
        "kept_terms": "pce",
        "degree": "pce",
        "coefficients": "pce",
    }
    for query, who in answered_by.items():
        with pytest.raises(UnsupportedQuery) as info:
            getattr(results["latin-hypercube"], query)
            getattr(results["latin-hypercube"], query)()
        assert str(info.value) == f"the latin-hypercube method cannot answer {query}(); {who} can"
    with pytest.raises(UnsupportedQuery) as info:
        results["latin-hypercube"].surrogate(SPACE.to_dataset(np.zeros((2, 1))))
    assert str(info.value) == "the latin-hypercube method cannot answer surrogate(); pce and kriging can"
    with pytest.raises(UnsupportedQuery) as info:
        pce.standard_error()
    assert str(info.value) == (
        "the pce method cannot answer standard_error(); "
        "monte-carlo and latin-hypercube and sobol-sampling can"
    )
    with pytest.raises(UserInputError, match="unknown output 'z'"):
        pce.cov("x", "z")


def test_surrogate_at_new_points_equals_the_model_where_it_is_exact() -> None:
    method = make_method("pce", SPACE, order=2)
    design = method.design(0)
    result = method.analyze(design, _rover_like(design))
    points = make_method("monte-carlo", SPACE, samples=7).design(9)
    predicted = result.surrogate(points)
    truth = _rover_like(points)
    np.testing.assert_allclose(predicted["x"].values, truth["x"].values, atol=1e-10)
    assert predicted["x"].dims == ("sample", "time") and predicted["x"].attrs["units"] == "m"
    with pytest.raises(UserInputError, match="lack parameters"):
        result.surrogate(points[["cohesion"]])


def test_deterministic_outputs_report_nan_sobol_indices() -> None:
    method = make_method("pce", SPACE, order=2)
    design = method.design(0)
    outputs = _rover_like(design)
    n = design.sizes["sample"]
    noise = 1e-17 * np.random.default_rng(4).normal(size=n)
    outputs["constant"] = ("sample", np.full(n, 3.0), {"units": "m"})
    # 0.1 is not a binary fraction: its mean over the runs is not 0.1, its "spread" not 0.
    outputs["tenth"] = ("sample", np.full(n, 0.1), {"units": "m"})
    # x at t = 0 plus float noise: zero next to the path's metres.
    outputs["x_noisy"] = outputs["x"] + xr.DataArray(noise, dims="sample") * xr.DataArray(
        [1, 0, 0, 0, 0, 0], dims="time"
    )
    result = method.analyze(design, outputs)
    deterministic, loo = result.deterministic(), result.loo_error()
    for name in ("constant", "tenth"):
        assert bool(deterministic[name]) and np.isnan(loo[name])
        assert np.isnan(result.sobol_first()[name]).all() and np.isnan(result.sobol_total()[name]).all()
    for name in ("x", "x_noisy"):
        assert (
            bool(deterministic[name].isel(time=0)) and not deterministic[name].isel(time=slice(1, None)).any()
        )
        assert np.isnan(result.sobol_total()[name][:, 0]).all() and np.isnan(loo[name].isel(time=0))
        assert np.isfinite(result.sobol_total()[name][:, 1:]).all()
        assert (loo[name].isel(time=slice(1, None)) < 1e-20).all()
    first_x = result.sobol_first()["x"].isel(time=-1)
    np.testing.assert_allclose(first_x.values, [0.8, 0.2], atol=1e-12)  # shares 0.1^2 : 0.05^2


def test_to_dataset_is_netcdf_safe_and_round_trips(tmp_path) -> None:
    for kind, settings in (("pce", {"quantile_samples": 2000}), ("latin-hypercube", {"samples": 30})):
        method = make_method(kind, SPACE, **settings)
        design = method.design(2)
        result = method.analyze(design, _rover_like(design))
        ds = result.to_dataset()
        assert {"x__mean", "x__std", "x__quantile", "ellipse__semi_major"} <= set(ds.data_vars)
        if kind == "pce":
            assert {"x__sobol_first", "x__sobol_total", "x__loo_error", "x__coefficients"} <= set(
                ds.data_vars
            )
            assert ds["x__deterministic"].dtype == np.int8
        else:
            assert "x__standard_error" in ds and "x__sobol_first" not in ds
        assert all(v.dtype != object for v in ds.variables.values())
        assert ds.attrs["method"] == kind and ds.attrs["n_runs"] == design.sizes["sample"]
        path = tmp_path / f"{kind}.nc"
        ds.to_netcdf(path, engine="h5netcdf")
        back = xr.open_dataset(path, engine="h5netcdf").load()
        xr.testing.assert_allclose(back["x__std"], ds["x__std"])
        assert back["x__mean"].attrs["units"] == "m"


def test_stored_quantiles_are_thinned_in_time_and_say_how() -> None:
    settings = {"stored_quantile_samples": 500, "stored_quantile_steps": 5, "quantile_seed": 3}
    method = make_method("pce", SPACE, **settings)
    design = method.design(0)
    result = method.analyze(design, _rover_like(design, n_time=41))
    stored = result.to_dataset(quantiles=(0.05, 0.95))["x__quantile"]
    steps = [0, 10, 20, 30, 40]
    assert stored.dims == ("quantile", "time") and stored.sizes["time"] == 41
    computed = ~np.isnan(stored).any("quantile")
    assert np.flatnonzero(computed.values).tolist() == steps
    # Exactly the surrogate quantiles of the stored sample size and seed, at those steps.
    exact = result.quantile([0.05, 0.95], n_samples=500, seed=3)["x"].isel(time=steps)
    np.testing.assert_allclose(stored.isel(time=steps).values, exact.values, rtol=1e-13)
    expected = "500 surrogate samples (seed 3), at most 5 evenly spaced steps of 'time'"
    assert stored.attrs["quantiles_from"].startswith(expected)
    for every in (None, 0):  # 0 for study files: TOML has no None
        everywhere = make_method("pce", SPACE, stored_quantile_steps=every, stored_quantile_samples=500)
        ds = everywhere.analyze(design, _rover_like(design, n_time=41)).to_dataset()
        assert not np.isnan(ds["x__quantile"]).any() and ds.attrs["quantiles_from"].endswith("every step")
    sampled = make_method("latin-hypercube", SPACE, samples=30)
    points = sampled.design(0)
    ds = sampled.analyze(points, _rover_like(points, n_time=41)).to_dataset()
    assert not np.isnan(ds["x__quantile"]).any() and "successful runs" in ds.attrs["quantiles_from"]


def test_bad_queries_and_points_are_user_errors_naming_the_value() -> None:
    pce = make_method("pce", SPACE)
    design = pce.design(0)
    results = [pce.analyze(design, _rover_like(design))]
    mc = make_method("monte-carlo", SPACE, samples=20)
    points = mc.design(0)
    results.append(mc.analyze(points, _rover_like(points)))
    for result in results:
        for q, shown in (
            (1.5, "quantile level 1.5"),
            ([0.5, -0.1], "quantile level -0.1"),
            ("median", "'median'"),
        ):
            with pytest.raises(UserInputError) as info:
                result.quantile(q)
            assert shown in str(info.value) and "[0, 1]" in str(info.value)
    space = ParameterSpace.from_mapping(
        {
            "k": {"distribution": "lognormal", "mean": 1.0, "std": 0.2},
            "u": {"distribution": "uniform", "lower": 0.0, "upper": 2.0},
        }
    )
    method = make_method("pce", space)
    design = method.design(0)
    y = (3 * design["u"] + 0 * design["k"]).assign_attrs(units="1")
    result = method.analyze(design, xr.Dataset({"y": y}))
    # The support's bounds themselves are fine.
    inside = xr.Dataset({"k": ("sample", [0.5, 1.5]), "u": ("sample", [0.0, 2.0])})
    np.testing.assert_allclose(result.surrogate(inside)["y"].values, [0.0, 6.0], atol=1e-10)
    for points, message in (
        (
            {"k": [0.5, -1.0], "u": [1.0, 1.0]},
            "surrogate points: parameter 'k' = -1.0 (sample 1) is outside its support: x > 0 (lognormal)",
        ),
        (
            {"k": [0.0, 1.0], "u": [1.0, 1.0]},
            "surrogate points: parameter 'k' = 0.0 (sample 0) is outside its support: x > 0 (lognormal)",
        ),
        (
            {"k": [1.0, 1.0, 1.0], "u": [2.5, 1.0, -1.0]},
            "surrogate points: parameter 'u' = 2.5 (sample 0 and 1 more) is outside its support: "
            "0 <= x <= 2 (uniform)",
        ),
    ):
        with pytest.raises(UserInputError) as info:
            result.surrogate(xr.Dataset({name: ("sample", v) for name, v in points.items()}))
        assert str(info.value) == message


@pytest.mark.parametrize(
    ("kind", "settings", "message"),
    [
        ("pce", {"oder": 2}, "unknown setting 'oder' (did you mean 'order'?)"),
        ("pce", {"order": 0}, "setting order = 0: must be an integer >= 1"),
        (
            "pce",
            {"design": "lhs"},
            "setting design = 'lhs': must be one of monte-carlo, latin-hypercube, sobol, srsm",
        ),
        ("pce", {"fit": "lasso"}, "setting fit = 'lasso': must be one of ols, lars, omp"),
        ("pce", {"samples": 3}, "samples = 3: must be >= the 6 terms"),
        ("pce", {"fit": "omp", "samples": 2}, "samples = 2: must be >= 3 (a sparse fit"),
        ("pce", {"q_norm": 0}, "setting q_norm = 0: must be a number in (0, 1]"),
        (
            "pce",
            {"stored_quantile_steps": 1},
            "setting stored_quantile_steps = 1: must be an integer >= 2, or 0 or None",
        ),
        (
            "pce",
            {"stored_quantile_samples": 5},
            "setting stored_quantile_samples = 5: must be an integer >= 10",
        ),
        ("pce", {"q_norm": True}, "setting q_norm = True: must be a number in (0, 1]"),
        ("pce", {"max_order": 0}, "setting max_order = 0: must be an integer >= 1"),
        (
            "pce",
            {"order": 3, "max_order": 2, "design": "sobol"},
            "setting max_order = 2: must be >= order = 3",
        ),
        ("pce", {"max_order": 5}, "set design = 'latin-hypercube', 'sobol' or 'monte-carlo'"),
        (
            "pce",
            {"max_order": 400, "design": "sobol"},
            "setting max_order = 400: a total-degree-400 basis in 2 parameters has 80601 terms",
        ),
        ("monte-carlo", {}, "setting 'samples' is required"),
        ("latin-hypercube", {"samples": 2.5}, "setting samples = 2.5: must be an integer >= 2"),
        ("neural-net", {}, "unknown method 'neural-net'"),
    ],
)
def test_invalid_settings_name_setting_value_and_what_is_allowed(
    kind: str, settings: dict, message: str
) -> None:
    with pytest.raises(UserInputError) as info:
        make_method(kind, SPACE, **settings)
    assert message in str(info.value)


def test_method_plans_runs_and_designs() -> None:
    pce = make_method("pce", SPACE)
    assert pce.settings == {
        "order": 2,
        "design": "srsm",
        "samples": None,
        "fit": "ols",
        "max_order": None,
        "q_norm": 1.0,
        "quantile_samples": 100_000,
        "quantile_seed": 0,
        "stored_quantile_samples": 10_000,
        "stored_quantile_steps": 101,
        "allow_failed_runs": False,  # a failed design point stops the fit (issue 14)
        "sobol_bootstrap": 200,  # resamples behind the Sobol intervals
    }
    assert pce.n_runs == 12 and pce.design(0).sizes["sample"] == 12
    assert make_method("pce", SPACE, order=3, samples=25).n_runs == 25
    assert make_method("latin-hypercube", SPACE, samples=17).design(0).attrs["design"] == "latin-hypercube"


def _peak_memory(n_time: int) -> float:
    method = make_method("pce", SPACE, order=2)
    design = method.design(0)
    outputs = _rover_like(design, n_time)
    tracemalloc.start()
    result = method.analyze(design, outputs)
    result.mean(), result.std(), result.sobol_first(), result.ellipses()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_statistics_memory_is_linear_in_the_number_of_time_steps() -> None:
    small, large = _peak_memory(5_000), _peak_memory(10_000)
    # Linear: doubling the steps at most about doubles the peak (a 2x2 covariance per step, not T x T).
    assert 1.5 < large / small < 2.3, (small, large)
    assert large < 200 * 10_000 * 8 * 3  # a few hundred doubles per step and output


# -- the sampling uncertainty of Monte Carlo statistics ----------------------------------------------
# Many independent Monte Carlo studies at once: the extra ``repeat`` dim rides along every
# reduction over ``sample``, as ``time`` would. Expected values come from the analytic moments
# (Ishigami: mean a / 2, variance from uqmob_analytic) or from the normal distribution, never from
# the code under test. With R repeats a 95 % interval's coverage has a binomial sd of
# sqrt(0.95 * 0.05 / R): 0.011 at R = 400, so the bounds below are about 3 sd wide.
REPEATS = 400


def _ishigami_repeats(n: int, seed: int) -> SampleResult:
    from uqmob_analytic.functions import ishigami

    x = np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(3, n, REPEATS))
    ds = xr.Dataset({"y": (("sample", "repeat"), ishigami(x))})
    return SampleResult("monte-carlo", ds, n_runs=n, n_failed=0, settings={})


def _normal_repeats(n: int, seed: int, rho: float = 0.6) -> SampleResult:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(2, n, REPEATS))
    ds = xr.Dataset(
        {
            "x": (("sample", "repeat"), 2.0 * a),
            "y": (("sample", "repeat"), rho * a + np.sqrt(1 - rho**2) * b),
        }
    )
    return SampleResult("monte-carlo", ds, n_runs=n, n_failed=0, settings={})


def _covered(interval: xr.DataArray, truth: float) -> float:
    lower, upper = interval.sel(bound="lower"), interval.sel(bound="upper")
    return float(((lower <= truth) & (truth <= upper)).mean())


def test_the_mean_interval_covers_the_true_mean_at_the_nominal_rate() -> None:
    from uqmob_analytic.functions import ishigami_statistics

    exact = ishigami_statistics()
    result = _ishigami_repeats(60, seed=11)
    assert 0.915 <= _covered(result.mean_interval()["y"], exact.mean) <= 0.985
    # the standard error is the spread of the means across the repeats (to ~ 1 / sqrt(2 R) = 3.5 %)
    spread = float(result.mean()["y"].std(ddof=1))
    assert float(result.standard_error()["y"].mean()) == pytest.approx(spread, rel=0.12)
    assert spread == pytest.approx(exact.std / np.sqrt(60), rel=0.12)


def test_the_std_standard_error_is_the_spread_of_stds_and_its_interval_covers() -> None:
    from uqmob_analytic.functions import ishigami_statistics

    exact = ishigami_statistics()
    result = _ishigami_repeats(200, seed=12)
    spread = float(result.std()["y"].std(ddof=1))
    assert float(result.std_standard_error()["y"].mean()) == pytest.approx(spread, rel=0.12)
    # Ishigami's output is far from normal (kurtosis ~ 3.6): the normal formula sigma / sqrt(2 (n - 1))
    # would be off, which the fourth-moment formula is not
    assert 0.915 <= _covered(result.std_interval()["y"], exact.std) <= 0.985
    normal = _normal_repeats(200, seed=13)
    se = float(normal.std_standard_error()["x"].mean())
    assert se == pytest.approx(2.0 / np.sqrt(2 * 199), rel=0.05)


def test_the_bootstrap_quantile_interval_covers_the_normal_quantiles() -> None:
    result = _normal_repeats(200, seed=14)
    levels = [0.05, 0.5, 0.95]
    interval = result.quantile_interval(levels)["x"]
    assert interval.dims == ("bound", "quantile", "repeat")
    for q in levels:
        truth = 2.0 * stats.norm.ppf(q)
        assert 0.9 <= _covered(interval.sel(quantile=q), truth) <= 0.99, q
    # every interval holds its estimate, and is reproducible (seeded)
    estimate = result.quantile(levels)["x"]
    assert bool(
        (interval.sel(bound="lower") <= estimate).all() & (estimate <= interval.sel(bound="upper")).all()
    )
    np.testing.assert_array_equal(interval.values, result.quantile_interval(levels)["x"].values)


def test_the_bootstrap_ellipse_intervals_cover_the_true_axes_and_angle() -> None:
    rho = 0.6
    result = _normal_repeats(200, seed=15, rho=rho)
    cov = np.array([[4.0, 2.0 * rho], [2.0 * rho, 1.0]])
    eigenvalues, vectors = np.linalg.eigh(cov)
    c = np.sqrt(-2 * np.log(1 - 0.95))
    major = vectors[:, 1]
    truth = {
        "semi_major": c * np.sqrt(eigenvalues[1]),
        "semi_minor": c * np.sqrt(eigenvalues[0]),
        "angle_deg": np.degrees(np.arctan(major[1] / major[0])),
        "center_x": 0.0,
    }
    intervals = result.ellipse_intervals(probabilities=[0.95]).sel(probability=0.95)
    for name, value in truth.items():
        assert 0.9 <= _covered(intervals[name], value) <= 0.99, name


def test_an_axis_near_vertical_gets_a_narrow_angle_interval() -> None:
    """Replicates at -89 and 89 deg are the same axis: the interval must not span every angle."""
    rng = np.random.default_rng(3)
    ds = xr.Dataset({"x": ("sample", rng.normal(0, 0.1, 300)), "y": ("sample", rng.normal(0, 3, 300))})
    interval = SampleResult("monte-carlo", ds, 300, 0, {}).ellipse_intervals(probabilities=[0.68])
    lower, upper = interval.angle_deg.values.ravel()
    assert upper - lower < 5.0 and (lower <= 90.0 <= upper or lower <= -90.0 <= upper)


def test_pce_final_samples_are_the_surrogate_at_the_last_step() -> None:
    method = make_method("pce", SPACE, order=1)
    design = method.design(seed=0)
    result = method.analyze(design, _rover_like(design, n_time=4))
    draws = result.final_samples(20_000, seed=1)
    assert draws["x"].dims == ("sample",) and draws["x"].attrs["units"] == "m"
    # x(t = 5) = 5 (1 + 0.1 c + 0.05 phi) with c, phi standard normal: mean 5, std 5 sqrt(0.0125)
    assert float(draws["x"].mean()) == pytest.approx(5.0, abs=0.02)
    assert float(draws["x"].std()) == pytest.approx(5 * np.sqrt(0.0125), rel=0.03)
    with pytest.raises(UnsupportedQuery, match="pce method cannot answer quantile_interval"):
        result.quantile_interval(0.5)


def test_the_intervals_do_not_depend_on_the_order_of_the_runs() -> None:
    """A study reread from its store may list its runs in another order: the same summary."""
    rng = np.random.default_rng(4)
    ds = xr.Dataset(
        {"x": ("sample", rng.normal(size=60)), "y": ("sample", rng.normal(size=60))},
        coords={"sample": np.arange(60)},
    )
    shuffled = ds.isel(sample=rng.permutation(60))
    a, b = (SampleResult("monte-carlo", d, 60, 0, {}) for d in (ds, shuffled))
    for query in ("ellipse_intervals", "std_interval"):
        xr.testing.assert_allclose(getattr(a, query)(), getattr(b, query)(), rtol=1e-12)
    xr.testing.assert_equal(a.quantile_interval([0.05, 0.5]), b.quantile_interval([0.05, 0.5]))
