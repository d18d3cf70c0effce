"""A field declared in a study: its checks, its mode parameters, its values."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob.errors import ParameterError
from uqmob.fields import RandomField, field_groups, mode_name, parse_field
from uqmob.parameters import ParameterSpace

X, Y = np.linspace(0.0, 40.0, 81), np.linspace(-10.0, 10.0, 41)
COHESION = {"mean": 8000.0, "std": 1000.0, "correlation_length_m": 5.0}


def test_every_problem_at_once() -> None:
    table = {"mean": "high", "std": 0.0, "kernel": "gaussian", "n_modes": 0, "variance_captured": 1.5}
    with pytest.raises(ParameterError) as info:
        parse_field("cohesion", table)
    text = str(info.value)
    for part in (
        "[parameters.cohesion].field.mean = 'high': must be a number",
        "[parameters.cohesion].field.std = 0.0: must be a number > 0",
        "[parameters.cohesion].field.correlation_length_m: missing (a number > 0 [m])",
        "[parameters.cohesion].field.kernel = 'gaussian': must be one of squared-exponential, exponential, "
        "matern-3/2",
        "give variance_captured or n_modes, not both",
        "variance_captured = 1.5: must be a number in (0, 1]",
        "n_modes = 0: must be a whole number >= 1",
    ):
        assert part in text
    with pytest.raises(ParameterError, match="must be > 0 for a lognormal field"):
        parse_field("k", {**COHESION, "mean": -1.0, "distribution": "lognormal"})


def test_modes_are_standard_normal_parameters_of_the_uq_layer() -> None:
    field = RandomField(parse_field("cohesion", {**COHESION, "n_modes": 20}), X, Y, units="Pa")
    params = field.mode_parameters()
    assert [p.name for p in params] == [mode_name("cohesion", k) for k in range(1, 21)]
    assert field.names[-1] == "cohesion_mode_20"
    space = ParameterSpace([*params])
    assert space.dimension == 20
    xi = np.array([[0.0] * 20, [1.0] * 20])
    assert np.array_equal(space.to_physical(xi.T), xi.T)  # standard normal: the identity map
    assert "20 modes capturing" in field.describe() and "separable eigen-solver" in field.describe()


def test_normal_field_values_have_the_declared_mean_and_std() -> None:
    field = RandomField(parse_field("cohesion", {**COHESION, "variance_captured": 0.99}), X, Y)
    xi = np.random.default_rng(0).standard_normal((4000, field.expansion.n_modes))
    values = field.values(xi, [3.0, 20.0], [0.0, 5.0])
    # Truncation keeps 99 % of the variance on average over the map.
    assert np.allclose(values.mean(axis=0), 8000.0, atol=4 * 1000 / np.sqrt(4000))
    assert np.allclose(values.std(axis=0), 1000.0 * np.sqrt(0.99), rtol=0.05)
    assert np.array_equal(field.values(np.zeros((1, field.expansion.n_modes)), 0.0, 0.0), [8000.0])


def test_lognormal_field_is_positive_with_the_declared_moments() -> None:
    spec = parse_field(
        "k", {"mean": 2.0, "std": 1.0, "correlation_length_m": 1e4, "distribution": "lognormal"}
    )
    field = RandomField(spec, X, Y)
    assert field.expansion.n_modes == 1  # a constant field: one lognormal number per sample
    xi = np.random.default_rng(1).standard_normal((20000, 1))
    values = field.values(xi, 10.0, 0.0)  # one point: shape (n_samples,)
    assert values.min() > 0
    s2 = field.expansion.variance_captured * np.log1p(0.25)  # the variance of log f actually kept
    mean = np.exp(np.log(2.0) - 0.5 * np.log1p(0.25) + 0.5 * s2)
    assert values.mean() == pytest.approx(mean, rel=0.02)
    assert np.log(values).std() == pytest.approx(np.sqrt(s2), rel=0.02)


def test_field_on_grid_and_per_sample() -> None:
    field = RandomField(parse_field("cohesion", COHESION), X, Y)
    xi = np.random.default_rng(2).standard_normal((5, field.expansion.n_modes))
    grid = field.grid_values(xi)
    assert grid.shape == (5, 81, 41)
    wheels_x, wheels_y = np.tile(X[[2, 2, 6, 6]], (5, 1)), np.tile(Y[[10, 14, 10, 14]], (5, 1))
    at_wheels = field.values_per_sample(xi, wheels_x, wheels_y)
    assert np.allclose(at_wheels, grid[:, [2, 2, 6, 6], [10, 14, 10, 14]], rtol=1e-12)


def test_field_groups_gather_modes() -> None:
    names = ["cohesion_mode_1", "friction_angle", "cohesion_mode_2", "k_phi_mode_1", "cohesion_mode_10"]
    assert field_groups(names) == {"cohesion": [0, 2, 4], "friction_angle": [1], "k_phi": [3]}
