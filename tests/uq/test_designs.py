"""Designs: stratification, reproducibility from one seed, and Isukapalli's SRSM collocation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from uqmob.designs import DESIGN_KINDS, make_design
from uqmob.errors import UserInputError
from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import Basis

MIXED = ParameterSpace.from_mapping(
    {
        "a": {"distribution": "normal", "mean": 5.0, "std": 2.0},
        "b": {"distribution": "uniform", "lower": -1.0, "upper": 3.0},
        "c": {"distribution": "lognormal", "mean": 2.0, "std": 1.0},
        "d": {"distribution": "beta", "alpha": 2.0, "beta": 3.0, "lower": 0.0, "upper": 1.0},
    }
)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 200), dimension=st.integers(1, 4), seed=st.integers(0, 2**32 - 1))
def test_latin_hypercube_has_one_point_per_stratum_per_dimension(n: int, dimension: int, seed: int) -> None:
    space = ParameterSpace(MIXED.parameters[:dimension])
    design = make_design("latin-hypercube", space, n, seed)
    for p in space.parameters:
        u = p.physical().fwd(design[p.name].values)  # back to the unit interval of this input
        strata = np.floor(np.clip(u, 0, 1 - 1e-12) * n).astype(int)
        assert sorted(strata.tolist()) == list(range(n))


@pytest.mark.parametrize("kind", DESIGN_KINDS)
def test_same_seed_same_design_other_seed_other_design(kind: str) -> None:
    a = make_design(kind, MIXED, 40, seed=7, order=2)
    b = make_design(kind, MIXED, 40, seed=7, order=2)
    assert a.identical(b)
    assert a.sizes["sample"] == 40 and a["sample"].values.tolist() == list(range(40))
    assert set(a.data_vars) == set(MIXED.names)
    if kind != "srsm":  # SRSM only uses the seed to break ties between equidistant candidates
        c = make_design(kind, MIXED, 40, seed=8, order=2)
        assert not np.allclose(a["a"].values, c["a"].values)


def test_designs_do_not_touch_the_global_random_state() -> None:
    np.random.seed(123)  # noqa: NPY002 - the legacy global state is what must stay untouched
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    for kind in DESIGN_KINDS:
        make_design(kind, MIXED, 16, seed=1, order=1)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002


@pytest.mark.parametrize("kind", ["monte-carlo", "latin-hypercube", "sobol"])
def test_random_designs_follow_the_input_distributions(kind: str) -> None:
    design = make_design(kind, MIXED, 4096, seed=3)
    for p in MIXED.parameters:
        result = stats.kstest(design[p.name].values, lambda x, p=p: p.physical().fwd(x))
        assert result.pvalue > 1e-3, (kind, p.name, result)


def test_srsm_for_two_normal_inputs_at_order_2() -> None:
    space = ParameterSpace.from_mapping(
        {
            "cohesion": {"distribution": "normal", "mean": 0.0, "std": 1.0},
            "friction_angle": {"distribution": "normal", "mean": 0.0, "std": 1.0},
        }
    )
    xi = space.to_standard(make_design("srsm", space, 12, seed=0, order=2))
    root = np.sqrt(3.0)  # roots of He_3: 0, +-sqrt(3)
    grid = {(a, b) for a in (-root, 0.0, root) for b in (-root, 0.0, root)}
    first = {tuple(np.round(col, 12)) for col in xi[:, :9].T}
    assert first == {tuple(np.round(g, 12)) for g in grid}
    assert tuple(xi[:, 0]) == (0.0, 0.0)  # the origin first
    radius = (xi**2).sum(axis=0)
    assert np.all(np.diff(radius[:9]) >= -1e-12)  # nearest the origin first
    # The 3x3 grid runs out: the rest come from the grid of He_4's roots (+-0.742, +-2.334) and
    # the origin, nearest first: one coordinate 0, the other +-0.742.
    he4 = np.polynomial.hermite_e.hermeroots([0, 0, 0, 0, 1])
    inner = np.min(np.abs(he4))
    extra = np.sort(np.abs(xi[:, 9:]), axis=0)
    np.testing.assert_allclose(extra, [[0.0] * 3, [inner] * 3], atol=1e-12)
    assert np.linalg.matrix_rank(Basis(space, 2).evaluate(xi)) == 6


@pytest.mark.parametrize("order", [1, 2, 3])
def test_srsm_design_determines_the_expansion(order: int) -> None:
    basis = Basis(MIXED, order)
    xi = MIXED.to_standard(make_design("srsm", MIXED, 2 * basis.n_terms, seed=0, order=order))
    assert len({tuple(c) for c in xi.T}) == xi.shape[1]  # no repeated point
    assert np.linalg.matrix_rank(basis.evaluate(xi)) == basis.n_terms


def test_design_errors_are_user_errors() -> None:
    with pytest.raises(UserInputError, match="unknown design 'lhs'"):
        make_design("lhs", MIXED, 10, seed=0)
    with pytest.raises(UserInputError, match="needs the expansion order"):
        make_design("srsm", MIXED, 10, seed=0)
    with pytest.raises(UserInputError, match="at least 15 points"):
        make_design("srsm", MIXED, 10, seed=0, order=2)
    with pytest.raises(UserInputError, match="n = 0"):
        make_design("monte-carlo", MIXED, 0, seed=0)
    for kind in DESIGN_KINDS:
        with pytest.raises(UserInputError) as info:
            make_design(kind, MIXED, 20, seed=-1, order=2)
        assert str(info.value) == f"{kind} design: seed = -1: must be an integer >= 0"
    with pytest.raises(UserInputError) as info:
        make_design("srsm", MIXED, 20, seed=0, order=-1)
    assert (
        str(info.value) == "srsm design: order = -1: must be an integer >= 1 (the expansion's total degree)"
    )
    with pytest.raises(UserInputError) as info:
        make_design("sobol", MIXED, 2.5, seed=1.5)
    assert str(info.value) == (
        "sobol design: design size n = 2.5: must be an integer >= 1; seed = 1.5: must be an integer >= 0"
    )
