"""Uncertain parameters: validation messages, standard variables and the maps both ways."""

from __future__ import annotations

import chaospy as cp
import numpy as np
import pytest

from uqmob.errors import ParameterError
from uqmob.parameters import DISTRIBUTIONS, ParameterSpace, UncertainParameter

DEFINITIONS = {
    "normal": {"mean": 2.0, "std": 0.5},
    "uniform": {"lower": -1.0, "upper": 3.0},
    "lognormal": {"mean": 2.0, "std": 0.8},
    "truncated-normal": {"mean": 1.0, "std": 2.0, "lower": 0.0, "upper": 4.0},
    "beta": {"alpha": 2.0, "beta": 5.0, "lower": 1.0, "upper": 3.0},
}


def _parameter(distribution: str) -> UncertainParameter:
    return UncertainParameter("p", distribution, DEFINITIONS[distribution])


@pytest.mark.parametrize("distribution", DISTRIBUTIONS)
def test_maps_are_inverse_and_standard_matches_physical_distribution(distribution: str) -> None:
    p = _parameter(distribution)
    u = np.linspace(0.01, 0.99, 41)
    xi = np.asarray(p.standard.inv(u))
    x = p.to_physical(xi)
    np.testing.assert_allclose(p.to_standard(x), xi, rtol=1e-12, atol=1e-12)
    # The map is monotone, so quantiles map to quantiles: x(xi(u)) is the physical inverse CDF.
    np.testing.assert_allclose(x, p.physical().inv(u), rtol=1e-8)


@pytest.mark.parametrize("distribution", ["normal", "lognormal"])
def test_mean_and_std_are_those_of_the_variable_itself(distribution: str) -> None:
    p = _parameter(distribution)
    physical = p.physical()
    assert float(cp.E(physical)) == pytest.approx(DEFINITIONS[distribution]["mean"], rel=1e-10)
    assert float(cp.Std(physical)) == pytest.approx(DEFINITIONS[distribution]["std"], rel=1e-10)


def test_standard_variables_follow_the_askey_scheme() -> None:
    space = ParameterSpace.from_mapping(
        {d.replace("-", "_"): {"distribution": d, **v} for d, v in DEFINITIONS.items()}
    )
    moments = [(float(cp.E(p.standard)), float(cp.Var(p.standard))) for p in space.parameters]
    assert moments[0] == pytest.approx((0.0, 1.0))  # normal: N(0, 1)
    assert moments[1] == pytest.approx((0.0, 1 / 3))  # uniform: U(-1, 1)
    assert moments[2] == pytest.approx((0.0, 1.0))  # lognormal: log is N(0, 1)


def test_paper_equation_7_is_affine() -> None:
    p = UncertainParameter("cohesion", "normal", {"mean": 8000.0, "std": 1000.0})
    np.testing.assert_allclose(p.to_physical(np.array([-2.0, 0.0, 1.5])), [6000.0, 8000.0, 9500.0])


def test_all_problems_collected_into_one_error_naming_where_parameter_key_and_value() -> None:
    with pytest.raises(ParameterError) as info:
        ParameterSpace.from_mapping(
            {
                "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 0.0},
                "friction_angle": {"distribution": "uniform", "lower": 35.0, "upper": 25.0},
                "density": {"distribution": "gausian", "mean": 1.0, "std": 1.0},
                "k_phi": {"distribution": "normal", "mean": 1.0, "sdt": 1.0},
                "n": {"distribution": "beta", "alpha": 1.0, "beta": 1.0, "lower": 0.0},
            },
            where="study.toml [parameters]",
        )
    lines = str(info.value).splitlines()
    assert len(lines) == 5, lines  # k_phi's misspelt std is one line, not also "missing 'std'"
    assert all(line.startswith("study.toml [parameters]: parameter ") for line in lines)
    text = str(info.value)
    assert "'cohesion': std = 0.0: must be > 0" in text
    assert "'friction_angle': lower = 35.0: must be < upper = 25.0" in text
    assert "'gausian': unknown" in text and "allowed: normal, uniform, lognormal" in text
    assert "sdt = 1.0: not a number of a normal (did you mean 'std'?)" in text
    assert "missing 'std'" not in text
    assert "'n': missing 'upper' (a beta needs alpha, beta, lower, upper)" in text


@pytest.mark.parametrize(
    ("definition", "message"),
    [
        ({"distribution": "lognormal", "mean": -1.0, "std": 1.0}, "mean = -1.0: must be > 0 for a lognormal"),
        (
            {"distribution": "beta", "alpha": 0.0, "beta": 1.0, "lower": 0.0, "upper": 1.0},
            "alpha = 0.0: must be > 0",
        ),
        ({"distribution": "normal", "mean": "8000", "std": 1.0}, "mean = '8000': must be a finite number"),
        ({"distribution": "normal", "mean": float("nan"), "std": 1.0}, "mean = nan: must be a finite number"),
        ({"mean": 1.0, "std": 1.0}, "missing 'distribution'"),
        (
            {"distribution": "truncated-normal", "mean": 0.0, "std": 1.0, "lower": 20.0, "upper": 30.0},
            "more than 8 std from the mean",
        ),
    ],
)
def test_invalid_definitions_name_the_parameter(definition: dict, message: str) -> None:
    with pytest.raises(ParameterError, match="parameter 'c'") as info:
        ParameterSpace.from_mapping({"c": definition})
    assert message in str(info.value)


def test_space_views_and_dataset() -> None:
    space = ParameterSpace.from_mapping(
        {
            "a": {"distribution": "normal", "mean": 1.0, "std": 2.0, "units": "Pa"},
            "b": {"distribution": "uniform", "lower": 0.0, "upper": 4.0},
        }
    )
    assert space.names == ("a", "b") and space.dimension == 2 and len(space) == 2
    ds = space.to_dataset(np.array([[0.0, 1.0], [-1.0, 1.0]]))
    assert ds["a"].values.tolist() == [1.0, 3.0] and ds["b"].values.tolist() == [0.0, 4.0]
    assert ds["a"].attrs["units"] == "Pa" and ds["sample"].values.tolist() == [0, 1]
    np.testing.assert_allclose(space.to_standard(ds), [[0.0, 1.0], [-1.0, 1.0]])
    assert "a ~ normal(mean=1, std=2) [Pa]" in space.describe()
    assert float(cp.E(space.chaospy_joint)[1]) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="shape"):
        space.to_physical(np.zeros((3, 2)))


def test_numpy_numbers_are_numbers_and_booleans_are_not() -> None:
    """One number check (uqmob.contract.is_real_number): np.float32(1.0) counts, True does not."""
    p = UncertainParameter("c", "normal", {"mean": np.float32(80.0), "std": np.int64(10)})
    assert p.numbers == {"mean": 80.0, "std": 10.0}
    with pytest.raises(ParameterError, match="std = True: must be a finite number"):
        UncertainParameter("c", "normal", {"mean": 1.0, "std": True})
    from uqmob.methods import make_method

    space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0.0, "upper": 1.0}})
    assert make_method("pce", space, q_norm=np.float32(0.5)).settings["q_norm"] == 0.5


def test_a_truncated_normal_may_be_one_sided_and_every_method_runs_on_it() -> None:
    """Normal(5, 10) truncated below at 0: the moments from scipy, the methods' estimates near them."""
    from scipy import stats

    from uqmob.methods import make_method

    space = ParameterSpace.from_mapping(
        {"c": {"distribution": "truncated-normal", "mean": 5.0, "std": 10.0, "lower": 0.0, "upper": np.inf}}
    )
    exact = stats.truncnorm(-0.5, np.inf, loc=5.0, scale=10.0)
    for kind, settings in (
        ("monte-carlo", {"samples": 4000}),
        ("latin-hypercube", {"samples": 4000}),
        ("pce", {}),
    ):
        method = make_method(kind, space, **settings)
        design = method.design(3)
        c = design["c"].values
        assert c.min() >= 0.0, kind
        import xarray as xr

        y = xr.Dataset({"y": ("sample", c**2, {"units": "1"})})  # a polynomial: PCE is exact
        mean = float(method.analyze(design, y).mean()["y"])
        # PCE: exact for a polynomial; sampling: within 4 standard errors of the sample mean
        tolerance = 1e-8 * exact.moment(2) if kind == "pce" else 4 * float(np.std(c**2)) / np.sqrt(c.size)
        assert mean == pytest.approx(exact.moment(2), abs=tolerance), kind
    with pytest.raises(ParameterError, match="needs one finite bound"):
        UncertainParameter("c", "truncated-normal", {"mean": 0, "std": 1, "lower": -np.inf, "upper": np.inf})
