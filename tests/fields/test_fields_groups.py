"""Grouped Sobol indices from PCE coefficients, against analytic variance decompositions."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob.fields import field_groups
from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import Basis
from uqmob.pce.fit import fit_ols
from uqmob.pce.groups import group_closed_indices, group_total_indices
from uqmob.pce.statistics import sobol_indices

NORMAL = {"distribution": "normal", "mean": 0.0, "std": 1.0}


def fitted(names: list[str], fn, order: int = 2, n: int = 200):
    space = ParameterSpace.from_mapping(dict.fromkeys(names, NORMAL))
    basis = Basis(space, order)
    xi = np.random.default_rng(0).standard_normal((len(names), n))
    fit = fit_ols(basis.evaluate(xi), fn(*xi)[:, None])
    return basis, fit.coefficients


def test_group_indices_of_a_known_polynomial() -> None:
    """y = a + 2 b + 3 a c (unit normals): Var = 1 + 4 + 9 = 14, every term orthonormal."""
    basis, c = fitted(["a", "b", "c"], lambda a, b, c: a + 2 * b + 3 * a * c)
    groups = {"ac": [0, 2], "b": [1], "a": [0], "c": [2], "all": [0, 1, 2]}
    total = {k: float(v[0]) for k, v in group_total_indices(c, basis.multi_indices, groups).items()}
    closed = {k: float(v[0]) for k, v in group_closed_indices(c, basis.multi_indices, groups).items()}
    expected_total = {"ac": 10 / 14, "b": 4 / 14, "a": 10 / 14, "c": 9 / 14, "all": 1.0}
    expected_closed = {"ac": 10 / 14, "b": 4 / 14, "a": 1 / 14, "c": 0.0, "all": 1.0}
    for key in groups:
        assert total[key] == pytest.approx(expected_total[key], abs=1e-10)
        assert closed[key] == pytest.approx(expected_closed[key], abs=1e-10)


def test_single_dimension_groups_are_the_usual_indices() -> None:
    basis, c = fitted(["a", "b", "c"], lambda a, b, c: np.sin(a) + 0.5 * b**2 + a * b * c, order=4, n=400)
    groups = {"a": [0], "b": [1], "c": [2]}
    total = group_total_indices(c, basis.multi_indices, groups)
    closed = group_closed_indices(c, basis.multi_indices, groups)
    usual_total = sobol_indices(c, basis.total_order_mask(), np.array([False]))
    usual_first = sobol_indices(c, basis.first_order_mask(), np.array([False]))
    for i, name in enumerate(groups):
        assert total[name][0] == pytest.approx(usual_total[i, 0], rel=1e-12)
        assert closed[name][0] == pytest.approx(usual_first[i, 0], rel=1e-12)


def test_a_field_group_total_is_not_the_sum_of_its_modes() -> None:
    """y = m1 + m2 + m1 m2 + f: Var = 4; the field {m1, m2} drives 3/4, its modes 2/4 each."""
    names = ["soil_mode_1", "soil_mode_2", "friction"]
    basis, c = fitted(names, lambda m1, m2, f: m1 + m2 + m1 * m2 + f)
    groups = field_groups(names)
    assert groups == {"soil": [0, 1], "friction": [2]}
    total = group_total_indices(c, basis.multi_indices, groups)
    assert float(total["soil"][0]) == pytest.approx(0.75, abs=1e-10)
    assert float(total["friction"][0]) == pytest.approx(0.25, abs=1e-10)
    per_mode = group_total_indices(c, basis.multi_indices, {"m1": [0], "m2": [1]})
    assert float(per_mode["m1"][0] + per_mode["m2"][0]) == pytest.approx(1.0, abs=1e-10)  # > 0.75


def test_deterministic_columns_get_nan() -> None:
    alpha = np.array([[0, 0], [1, 0], [0, 1]])
    c = np.array([[1.0, 5.0], [1.0, 0.0], [1.0, 0.0]])
    out = group_total_indices(c, alpha, {"a": [0]}, is_deterministic=np.array([False, True]))
    assert out["a"][0] == pytest.approx(0.5) and np.isnan(out["a"][1])
