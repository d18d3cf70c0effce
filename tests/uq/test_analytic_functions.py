"""PCE and Monte Carlo against test functions with known moments and Sobol indices.

Tolerances: a PCE's error is set by the truncation, which its LOO error estimates; for the
smooth Ishigami function at order 10 and the linear/product models it is tiny, for the g
function (a kink at 1/2) a few 1e-3. Monte Carlo must land within 4 standard errors of the
mean (a false alarm probability of 6e-5), and its error must fall like 1/sqrt(n).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob_analytic.ishigami import Ishigami

UNIFORM_PI = {"distribution": "uniform", "lower": -np.pi, "upper": np.pi}
ISHIGAMI_SPACE = ParameterSpace.from_mapping({"x1": UNIFORM_PI, "x2": UNIFORM_PI, "x3": UNIFORM_PI})
ISHIGAMI = Ishigami.analytic()


def _ishigami(method):
    design = method.design(seed=11)
    return method.analyze(design, Ishigami().simulate(design, {}))


def test_pce_of_ishigami_recovers_moments_and_sobol_indices() -> None:
    method = make_method("pce", ISHIGAMI_SPACE, order=10, design="latin-hypercube", samples=2 * 286)
    result = _ishigami(method)
    assert float(result.loo_error()["y"]) < 1e-3
    assert float(result.mean()["y"]) == pytest.approx(ISHIGAMI["mean"], abs=0.02)
    assert float(result.var()["y"]) == pytest.approx(ISHIGAMI["variance"], rel=0.01)
    for name in ISHIGAMI_SPACE.names:
        assert float(result.sobol_first()["y"].sel(parameter=name)) == pytest.approx(
            ISHIGAMI["first"][name], abs=0.01
        )
        assert float(result.sobol_total()["y"].sel(parameter=name)) == pytest.approx(
            ISHIGAMI["total"][name], abs=0.01
        )
    # y_t = y * t: same indices at every t > 0; t = 0 is deterministic, so its indices are NaN.
    first_t = result.sobol_first()["y_t"]
    assert np.isnan(first_t.isel(time=0)).all()
    later = first_t.isel(time=slice(1, None)).values
    np.testing.assert_allclose(
        later, np.broadcast_to(result.sobol_first()["y"].values[:, None], later.shape), atol=1e-9
    )
    assert bool(result.deterministic()["y_t"].isel(time=0)) and not bool(result.deterministic()["y"])


def test_monte_carlo_of_ishigami_lands_within_its_standard_error() -> None:
    result = _ishigami(make_method("monte-carlo", ISHIGAMI_SPACE, samples=20_000))
    sem = float(result.standard_error()["y"])
    assert abs(float(result.mean()["y"]) - ISHIGAMI["mean"]) < 4 * sem
    # Var of the sample variance ~ (mu4 - sigma^4) / n; use a generous 4 sigma with mu4 <= 3 sigma^4 * 2.
    assert float(result.var()["y"]) == pytest.approx(ISHIGAMI["variance"], rel=4 * np.sqrt(5 / 20_000))


def _g_function(design: xr.Dataset, a: np.ndarray) -> xr.Dataset:
    x = np.stack([design[f"x{i}"].values for i in range(len(a))])
    g = np.prod((np.abs(4 * x - 2) + a[:, None]) / (1 + a[:, None]), axis=0)
    return xr.Dataset({"g": ("sample", g, {"units": "1"})})


def test_pce_of_sobol_g_function() -> None:
    a = np.array([0.0, 1.0, 9.0])
    space = ParameterSpace.from_mapping(
        {f"x{i}": {"distribution": "uniform", "lower": 0.0, "upper": 1.0} for i in range(3)}
    )
    partial = 1 / (3 * (1 + a) ** 2)
    variance = np.prod(1 + partial) - 1
    first = partial / variance
    total = partial * np.prod(1 + partial) / (1 + partial) / variance
    method = make_method("pce", space, order=8, design="latin-hypercube", samples=3 * 165)
    design = method.design(seed=0)
    result = method.analyze(design, _g_function(design, a))
    assert float(result.mean()["g"]) == pytest.approx(1.0, abs=0.01)
    assert float(result.var()["g"]) == pytest.approx(variance, rel=0.02)
    np.testing.assert_allclose(result.sobol_first()["g"].values, first, atol=0.02)
    np.testing.assert_allclose(result.sobol_total()["g"].values, total, atol=0.02)


def _linear_product_space() -> ParameterSpace:
    return ParameterSpace.from_mapping(
        {
            "a": {"distribution": "normal", "mean": 1.0, "std": 0.5},
            "b": {"distribution": "normal", "mean": -2.0, "std": 1.5},
            "c": {"distribution": "normal", "mean": 0.5, "std": 2.0},
        }
    )


def _linear_product(design: xr.Dataset) -> xr.Dataset:
    a, b, c = (design[n].values for n in "abc")
    return xr.Dataset(
        {
            "linear": ("sample", 3 * a + b - 0.5 * c, {"units": "1"}),
            "product": ("sample", a * b, {"units": "1"}),
        }
    )


@pytest.mark.parametrize("design", ["srsm", "sobol"])
def test_pce_of_linear_and_product_models_with_normal_inputs(design: str) -> None:
    method = make_method("pce", _linear_product_space(), order=2, design=design)
    points = method.design(seed=5)
    result = method.analyze(points, _linear_product(points))
    shares = np.array([(3 * 0.5) ** 2, 1.5**2, (0.5 * 2.0) ** 2])
    np.testing.assert_allclose(result.sobol_first()["linear"].values, shares / shares.sum(), atol=1e-12)
    np.testing.assert_allclose(result.sobol_total()["linear"].values, shares / shares.sum(), atol=1e-12)
    # a b with independent normals: Var = mu_a^2 s_b^2 + mu_b^2 s_a^2 + s_a^2 s_b^2.
    va, vb, vab = 1.0**2 * 1.5**2, 2.0**2 * 0.5**2, 0.5**2 * 1.5**2
    total_variance = va + vb + vab
    assert float(result.mean()["product"]) == pytest.approx(-2.0, abs=1e-12)
    assert float(result.var()["product"]) == pytest.approx(total_variance, rel=1e-12)
    np.testing.assert_allclose(
        result.sobol_first()["product"].values, [vb / total_variance, va / total_variance, 0.0], atol=1e-12
    )
    np.testing.assert_allclose(
        result.sobol_total()["product"].values,
        [(vb + vab) / total_variance, (va + vab) / total_variance, 0.0],
        atol=1e-12,
    )
    assert float(result.cov("linear", "product")) == pytest.approx(3 * (-2.0) * 0.25 + 1.0 * 2.25, rel=1e-12)


#: y = exp(a . xi) of standardised normal inputs: lognormal, with every moment and index in closed form.
EXP_A = np.array([0.6, 0.4, 0.2])
EXP_SPACE = ParameterSpace.from_mapping(
    {
        "p0": {"distribution": "normal", "mean": 2.0, "std": 0.5},
        "p1": {"distribution": "normal", "mean": -1.0, "std": 3.0},
        "p2": {"distribution": "normal", "mean": 0.0, "std": 1.0},
    }
)


def _exponential(design: xr.Dataset) -> xr.Dataset:
    xi = np.stack(
        [(design[p.name].values - p.numbers["mean"]) / p.numbers["std"] for p in EXP_SPACE.parameters]
    )
    return xr.Dataset({"y": ("sample", np.exp(EXP_A @ xi), {"units": "1"})})


def _exponential_exact() -> dict:
    s2 = float(EXP_A @ EXP_A)
    variance = np.exp(s2) * (np.exp(s2) - 1)
    first = (np.exp(EXP_A**2) - 1) / (np.exp(s2) - 1)
    total = (np.exp(s2) - np.exp(s2 - EXP_A**2)) / (np.exp(s2) - 1)
    raw = [np.exp(k**2 * s2 / 2) for k in range(5)]  # E[y^k] of the lognormal
    m = raw[1]
    fourth = raw[4] - 4 * m * raw[3] + 6 * m**2 * raw[2] - 3 * m**4
    return {"mean": np.exp(s2 / 2), "variance": variance, "first": first, "total": total, "mu4": fourth}


def test_pce_of_an_exponential_of_normal_inputs_lands_within_its_loo_error() -> None:
    """Hermite truncation error is real here (no polynomial is exact), and the LOO error bounds it.

    With ``e = y_pce - y`` of relative mean square ``eps = E[e^2] / Var y`` (which the LOO error
    estimates), the mean is off by at most ``sqrt(eps Var)``, and so is the standard deviation and the
    square root of every partial variance (each is the norm of a projection of ``y``, and
    projections shrink ``e``); the tolerance is 3 of those, for the LOO estimate's own scatter
    (measured over seeds and degrees 4-6, the mean was off by 0.01-0.15 of ``sqrt(loo Var)``).
    """
    exact = _exponential_exact()
    method = make_method("pce", EXP_SPACE, order=6, design="latin-hypercube")  # 84 terms, 168 runs
    design = method.design(seed=2)
    result = method.analyze(design, _exponential(design))
    loo = float(result.loo_error()["y"])
    # The degree-6 truncation leaves a relative variance sum_{k>4} |a|^(2k)/k! / (e^|a|^2 - 1).
    s2 = float(EXP_A @ EXP_A)
    truncation = sum(s2**k / np.prod(np.arange(1.0, k + 1)) for k in range(7, 40)) / (np.exp(s2) - 1)
    fresh = make_method("monte-carlo", EXP_SPACE, samples=20_000).design(seed=7)
    error = result.surrogate(fresh)["y"].values - _exponential(fresh)["y"].values
    actual = float(np.mean(error**2)) / exact["variance"]
    # No degree-6 polynomial beats the projection; the LOO error, from 168 runs that rarely reach
    # the tails where a lognormal's error lives, estimates the actual error to within ~20x.
    assert truncation <= actual and actual / 30 < loo < 30 * actual, (truncation, actual, loo)
    bound = 3 * np.sqrt(loo * exact["variance"])
    assert abs(float(result.mean()["y"]) - exact["mean"]) < bound
    assert abs(float(result.std()["y"]) - np.sqrt(exact["variance"])) < bound
    for query, key in ((result.sobol_first, "first"), (result.sobol_total, "total")):
        partial = np.sqrt(query()["y"].values * float(result.var()["y"]))
        np.testing.assert_array_less(np.abs(partial - np.sqrt(exact[key] * exact["variance"])), bound)
    # Not vacuous: the bound is a small fraction of what it bounds.
    assert bound < 0.02 * np.sqrt(exact["variance"]), (bound, loo)


@pytest.mark.parametrize("kind", ["monte-carlo", "latin-hypercube"])
def test_sampling_of_an_exponential_of_normal_inputs_lands_within_its_standard_error(kind: str) -> None:
    exact = _exponential_exact()
    n = 20_000
    method = make_method(kind, EXP_SPACE, samples=n)
    design = method.design(seed=3)
    result = method.analyze(design, _exponential(design))
    # 4 standard errors: a false alarm probability of 6e-5 each (LHS only does better).
    assert abs(float(result.mean()["y"]) - exact["mean"]) < 4 * float(result.standard_error()["y"])
    variance_error = np.sqrt((exact["mu4"] - exact["variance"] ** 2) / n)
    assert abs(float(result.var()["y"]) - exact["variance"]) < 4 * variance_error
    q = result.quantile([0.05, 0.95])["y"].values
    # y is lognormal with log-std |a|: its quantiles are exp(|a| z_q); the quantile's standard
    # error is sqrt(q (1 - q) / n) / density.
    log_std = np.sqrt(float(EXP_A @ EXP_A))
    z = np.array([-1.6448536269514722, 1.6448536269514722])
    truth = np.exp(log_std * z)
    density = np.exp(-(z**2) / 2) / np.sqrt(2 * np.pi) / (log_std * truth)
    np.testing.assert_array_less(np.abs(q - truth), 4 * np.sqrt(0.05 * 0.95 / n) / density)


@pytest.mark.parametrize("kind", ["monte-carlo", "latin-hypercube"])
def test_sampling_error_of_the_mean_shrinks_like_one_over_sqrt_n(kind: str) -> None:
    space = _linear_product_space()
    errors = {}
    for n in (100, 1600):
        method = make_method(kind, space, samples=n)
        estimates = []
        for seed in range(60):
            design = method.design(seed)
            estimates.append(float(method.analyze(design, _linear_product(design)).mean()["product"]))
        errors[n] = np.sqrt(np.mean((np.array(estimates) + 2.0) ** 2))
    ratio = errors[100] / errors[1600]
    if kind == "monte-carlo":
        # RMS error sigma/sqrt(n): expected ratio 4; with 60 repetitions each RMS is within ~20 %.
        assert 2.8 < ratio < 5.6, errors
        assert errors[1600] == pytest.approx(np.sqrt(1.0 * 2.25 + 4.0 * 0.25 + 0.25 * 2.25) / 40, rel=0.3)
    else:
        # LHS removes the additive part of the variance: at least as fast as 1/sqrt(n).
        assert ratio > 2.8, errors
