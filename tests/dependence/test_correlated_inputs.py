"""Correlated inputs (a Gaussian copula): moments of a linear model against the closed form, through
every method, and one clear message for each bad ``[correlation]`` table."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import uqmob
from uqmob.backend import OutputInfo, ParameterInfo, function_backend
from uqmob.dependence import CorrelatedParameterSpace
from uqmob.errors import StudyError
from uqmob.methods import make_method

MEANS, STDS, RHO = (1.0, -2.0), (0.5, 1.5), -0.6
COEFFICIENTS = (1.0, 2.0)  # y = a + 2 b


def _space() -> CorrelatedParameterSpace:
    return CorrelatedParameterSpace.from_mapping(
        {
            name: {"distribution": "normal", "mean": m, "std": s}
            for name, m, s in zip("ab", MEANS, STDS, strict=True)
        },
        correlation=np.array([[1.0, RHO], [RHO, 1.0]]),
    )


def _linear(design: xr.Dataset) -> xr.Dataset:
    y = COEFFICIENTS[0] * design["a"] + COEFFICIENTS[1] * design["b"]
    return xr.Dataset({"y": y.assign_attrs(units="1")})


EXACT_MEAN = COEFFICIENTS[0] * MEANS[0] + COEFFICIENTS[1] * MEANS[1]
EXACT_VAR = (
    (COEFFICIENTS[0] * STDS[0]) ** 2
    + (COEFFICIENTS[1] * STDS[1]) ** 2
    + 2 * COEFFICIENTS[0] * COEFFICIENTS[1] * RHO * STDS[0] * STDS[1]
)


def test_pce_moments_are_exact_for_a_linear_model() -> None:
    method = make_method("pce", _space(), order=1)
    design = method.design(seed=3)
    result = method.analyze(design, _linear(design))
    assert float(result.mean()["y"]) == pytest.approx(EXACT_MEAN, rel=1e-12)
    assert float(result.var()["y"]) == pytest.approx(EXACT_VAR, rel=1e-12)


@pytest.mark.parametrize("kind", ["monte-carlo", "latin-hypercube"])
def test_sampling_moments_match_within_their_standard_errors(kind: str) -> None:
    n = 4000
    method = make_method(kind, _space(), samples=n)
    design = method.design(seed=11)
    result = method.analyze(design, _linear(design))
    # the sample mean's standard error is sqrt(var / n); the sample variance's is var sqrt(2 / n)
    assert abs(float(result.mean()["y"]) - EXACT_MEAN) < 4 * np.sqrt(EXACT_VAR / n)
    assert abs(float(result.var()["y"]) - EXACT_VAR) < 4 * EXACT_VAR * np.sqrt(2 / n)
    assert np.corrcoef(design["a"], design["b"])[0, 1] == pytest.approx(RHO, abs=4 / np.sqrt(n))


def test_marginals_survive_the_copula() -> None:
    """A lognormal and a uniform input keep their own distributions; the maps invert each other."""
    space = CorrelatedParameterSpace.from_mapping(
        {
            "k": {"distribution": "lognormal", "mean": 2.0, "std": 0.5},
            "u": {"distribution": "uniform", "lower": 10.0, "upper": 20.0},
        },
        correlation=np.array([[1.0, 0.7], [0.7, 1.0]]),
    )
    z = np.random.default_rng(5).standard_normal((2, 100_000))
    x = space.to_physical(z)
    np.testing.assert_allclose(space.to_standard(x), z, atol=1e-8)
    assert x[0].mean() == pytest.approx(2.0, rel=0.01) and x[0].std() == pytest.approx(0.5, rel=0.02)
    assert x[1].min() >= 10 and x[1].max() <= 20
    assert np.histogram(x[1], bins=10, range=(10, 20))[0] == pytest.approx(np.full(10, 10_000), rel=0.05)
    # the normal scores carry the copula's correlation
    u = space.cholesky @ z
    assert np.corrcoef(u)[0, 1] == pytest.approx(0.7, abs=0.01)


@function_backend(
    "copula-linear",
    [ParameterInfo("a", "1", 0.0, "first input"), ParameterInfo("b", "1", 0.0, "second input")],
    {"y": OutputInfo("1")},
)
def CopulaLinear(params, scenario):  # a backend class, made from a function
    return {"y": COEFFICIENTS[0] * params["a"] + COEFFICIENTS[1] * params["b"]}


def _study(correlation: dict) -> dict:
    return {
        "study": {"name": "copula", "backend": CopulaLinear, "seed": 2},
        "parameters": {
            name: {"distribution": "normal", "mean": m, "std": s}
            for name, m, s in zip("ab", MEANS, STDS, strict=True)
        },
        "correlation": correlation,
        "methods": [
            {"name": "pce", "kind": "pce", "order": 1},
            {"name": "mc", "kind": "monte-carlo", "samples": 2000},
        ],
    }


def test_a_study_with_correlation_runs_every_method() -> None:
    study = uqmob.load_study(_study({"pairs": [{"pair": ["a", "b"], "rho": RHO}]}))
    results = uqmob.run(study)
    assert float(results.result("pce").var()["y"]) == pytest.approx(EXACT_VAR, rel=1e-10)
    mc = results.result("mc")
    assert abs(float(mc.mean()["y"]) - EXACT_MEAN) < 4 * np.sqrt(EXACT_VAR / 2000)
    runs = results.runs("mc")
    assert np.corrcoef(runs["a"], runs["b"])[0, 1] == pytest.approx(RHO, abs=4 / np.sqrt(2000))


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            {"pairs": [{"pair": ["a", "c"], "rho": 0.2}]},
            "[correlation].pairs[0].pair: 'c' is not a parameter",
        ),
        ({"pairs": [{"pair": ["a", "b"], "rho": 1.0}]}, "[correlation].pairs[0].rho = 1.0: must be strictly"),
        ({"matrix": [[1.0, 0.5], [0.4, 1.0]]}, "the correlation matrix is not symmetric"),
        ({"matrix": [[1.0, 0.5, 0.0], [0.5, 1.0, 0.0]]}, "must be 2 x 2"),
        ({"matrix": [[1.0, 0.5], [0.5, 1.0]], "pairs": []}, "give pairs or matrix, not both"),
        ({"pair": []}, "[correlation].pair: unknown key (did you mean 'pairs'?)"),
    ],
)
def test_bad_correlation_tables_get_one_clear_message(table: dict, message: str) -> None:
    with pytest.raises(StudyError) as caught:
        uqmob.load_study(_study(table), source="copula.toml")
    lines = str(caught.value).splitlines()
    assert [line for line in lines if message in line], lines
    assert all(line.startswith("copula.toml: ") for line in lines)


def test_a_non_positive_definite_matrix_is_refused() -> None:
    three = {
        "study": {"name": "c3", "backend": "ishigami", "seed": 1},
        "parameters": {
            f"x{i}": {"distribution": "uniform", "lower": -3.14, "upper": 3.14} for i in (1, 2, 3)
        },
        "correlation": {"matrix": [[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]]},
        "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 10}],
    }
    with pytest.raises(StudyError, match="not positive definite"):
        uqmob.load_study(three, source="c3.toml")


def test_compare_lists_a_correlation_that_differs(tmp_path) -> None:
    """A prediction with the posterior differs from the prior one by its correlation too: compare says so."""
    from uqmob.report.compare import write_comparison

    def study(correlation: dict | None) -> dict:
        data = {
            "study": {"name": "c", "backend": "ishigami", "seed": 1},
            "parameters": {
                f"x{i}": {"distribution": "uniform", "lower": -3.14, "upper": 3.14} for i in (1, 2)
            },
            "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 16}],
        }
        if correlation is not None:
            data["correlation"] = correlation
        return data

    uqmob.run(study(None), out=tmp_path / "a", report=False)
    uqmob.run(study({"pairs": [{"pair": ["x1", "x2"], "rho": 0.4}]}), out=tmp_path / "b", report=False)
    text = write_comparison([tmp_path / "a", tmp_path / "b"], tmp_path / "cmp").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| correlation |"))
    assert "x1, x2" in row and "| 0 |" in row and "| 0.4 |" in row
