"""Second-order and closed Sobol indices from PCE coefficients, and the PCE bootstrap intervals."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from toolbox_cases import ISHIGAMI_S13, ishigami_outputs, ishigami_space

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace


@pytest.fixture(scope="module")
def ishigami_degree_12():
    space = ishigami_space()
    method = make_method("pce", space, order=12, design="sobol", samples=1024, sobol_bootstrap=0)
    design = method.design(seed=4)
    return method.analyze(design, ishigami_outputs(design))


def test_ishigami_second_order_from_degree_12(ishigami_degree_12):
    assert ISHIGAMI_S13 == pytest.approx(0.2437, abs=5e-5)  # the reference value itself
    s2 = ishigami_degree_12.sobol_second()["y"]
    assert float(s2.sel(parameter="x1", parameter_2="x3")) == pytest.approx(ISHIGAMI_S13, abs=0.01)
    assert float(s2.sel(parameter="x3", parameter_2="x1")) == float(s2.sel(parameter="x1", parameter_2="x3"))
    for a, b in (("x1", "x2"), ("x2", "x3")):
        assert abs(float(s2.sel(parameter=a, parameter_2=b))) < 1e-3
    # diagonal: the first-order indices (S_1 = 0.3139, S_2 = 0.4424, S_3 = 0)
    first = ishigami_degree_12.sobol_first()["y"]
    np.testing.assert_allclose(np.diag(s2.values), first.values)
    np.testing.assert_allclose(first.values, [0.3139, 0.4424, 0.0], atol=0.01)


def test_closed_index_adds_main_effects_and_interaction(ishigami_degree_12):
    r = ishigami_degree_12
    s2 = r.sobol_second()["y"]
    closed = float(r.sobol_closed(["x1", "x3"])["y"])
    expected = float(s2.sel(parameter="x1", parameter_2="x1") + s2.sel(parameter="x3", parameter_2="x3"))
    expected += float(s2.sel(parameter="x1", parameter_2="x3"))
    assert closed == pytest.approx(expected, rel=1e-12)
    assert float(r.sobol_closed(["x1", "x2", "x3"])["y"]) == pytest.approx(1.0, rel=1e-12)
    assert float(r.sobol_subset(["x1", "x3"])["y"]) == pytest.approx(
        float(s2.sel(parameter="x1", parameter_2="x3"))
    )


def test_additive_model_has_no_interactions():
    u = {"distribution": "uniform", "lower": -1.0, "upper": 2.0}
    space = ParameterSpace.from_mapping(
        {"a": u, "b": u, "c": {"distribution": "normal", "mean": 1.0, "std": 0.5}}
    )
    method = make_method("pce", space, order=3, design="latin-hypercube", samples=60, sobol_bootstrap=0)
    design = method.design(seed=1)
    y = design["a"] ** 3 + 2 * design["b"] ** 2 - design["c"]
    result = method.analyze(design, xr.Dataset({"y": y.assign_attrs(units="m")}))
    s2 = result.sobol_second()["y"].values
    off = s2[~np.eye(3, dtype=bool)]
    assert np.abs(off).max() < 1e-20  # squares of round-off coefficients
    assert np.diag(s2).sum() == pytest.approx(1.0, abs=1e-12)


def test_unknown_parameter_in_closed_index_is_a_user_error(ishigami_degree_12):
    from uqmob.errors import UserInputError

    with pytest.raises(UserInputError, match="x4"):
        ishigami_degree_12.sobol_closed(["x1", "x4"])


def test_pce_bootstrap_intervals_bracket_the_estimate_and_the_truth():
    space = ishigami_space()
    method = make_method("pce", space, order=8, design="sobol", samples=512, sobol_bootstrap=100)
    design = method.design(seed=2)
    result = method.analyze(design, ishigami_outputs(design))
    _, total = result.sobol_interval_95()
    point = result.sobol_total()["y"].values
    low, high = total["y"].sel(bound="lower").values, total["y"].sel(bound="upper").values
    assert np.all(low <= point + 1e-12) and np.all(point <= high + 1e-12)
    assert np.all(high - low > 0) and np.all(high - low < 0.1)
    exact_total = np.array([0.5576, 0.4424, 0.2437])
    assert np.all((low - 0.01 <= exact_total) & (exact_total <= high + 0.01))
    extras = result.summary_extras()
    assert extras["sobol_interval_95"]["total"]["y"]["x3"] == pytest.approx([low[2], high[2]])
    assert extras["sobol_second"]["y"]["x1"]["x3"] == pytest.approx(ISHIGAMI_S13, abs=0.02)


def test_closed_subset_index_is_the_group_closed_index_and_both_match_a_plain_sum():
    from uqmob.pce.groups import group_closed_indices, group_total_indices
    from uqmob.pce.interactions import subset_index

    rng = np.random.default_rng(3)
    alpha = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [1, 1, 0], [0, 1, 1], [1, 0, 3], [1, 1, 1]])
    c = rng.normal(size=(len(alpha), 4))
    det = np.array([False, False, True, False])
    var = (c[1:] ** 2).sum(axis=0)
    for subset in ([0], [0, 1], [1, 2], [0, 1, 2]):
        active = [set(np.flatnonzero(a)) for a in alpha]
        inside = [j for j, s in enumerate(active) if s and s <= set(subset)]
        exact = [j for j, s in enumerate(active) if s == set(subset)]
        touching = [j for j, s in enumerate(active) if s & set(subset)]
        expected = np.where(det, np.nan, (c[inside] ** 2).sum(axis=0) / var)
        closed = subset_index(alpha, c, subset, det, closed=True)
        np.testing.assert_allclose(closed, expected, rtol=1e-13)
        grouped = group_closed_indices(c, alpha, {"u": subset}, det)["u"]
        np.testing.assert_allclose(grouped, closed, rtol=1e-13)
        np.testing.assert_allclose(
            subset_index(alpha, c, subset, det), np.where(det, np.nan, (c[exact] ** 2).sum(axis=0) / var)
        )
        np.testing.assert_allclose(
            group_total_indices(c, alpha, {"u": subset}, det)["u"],
            np.where(det, np.nan, (c[touching] ** 2).sum(axis=0) / var),
        )
