"""The orthonormal basis, exact reproduction of polynomials, and the analytic leave-one-out error."""

from __future__ import annotations

import chaospy as cp
import numpoly
import numpy as np
import pytest
import xarray as xr
from hypothesis import example, given, settings
from hypothesis import strategies as st

from uqmob.designs import make_design
from uqmob.errors import SimulationError
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import Basis, number_of_terms
from uqmob.pce.fit import fit_ols

FAMILIES = {
    "normal": {"mean": 3.0, "std": 0.5},
    "uniform": {"lower": 1.0, "upper": 2.0},
    "lognormal": {"mean": 1.0, "std": 0.3},
    "truncated-normal": {"mean": 0.0, "std": 1.0, "lower": -1.0, "upper": 2.5},
    "beta": {"alpha": 2.0, "beta": 4.0, "lower": 0.0, "upper": 1.0},
}


def _space(kind: str, dimension: int) -> ParameterSpace:
    return ParameterSpace.from_mapping(
        {f"p{i}": {"distribution": kind, **FAMILIES[kind]} for i in range(dimension)}
    )


@pytest.mark.parametrize("kind", FAMILIES)
def test_basis_is_orthonormal_and_equals_chaospy(kind: str) -> None:
    space = _space(kind, 2)
    basis = Basis(space, 3)
    nodes, weights = cp.generate_quadrature(6, space.standard_joint, rule="gaussian")
    psi = basis.evaluate(nodes)
    np.testing.assert_allclose(psi.T @ (weights[:, None] * psi), np.eye(basis.n_terms), atol=1e-9)
    reference = cp.generate_expansion(3, space.standard_joint, normed=True)
    assert basis.n_terms == len(reference) == number_of_terms(2, 3)
    # Same terms in the same graded reverse-lexicographic order.
    np.testing.assert_allclose(psi, np.asarray(reference(*nodes)).T, atol=1e-9)


def test_masks_select_the_terms_of_each_parameter() -> None:
    basis = Basis(_space("normal", 3), 2)
    first, total = basis.first_order_mask(), basis.total_order_mask()
    for alpha, f, t in zip(basis.multi_indices, first.T, total.T, strict=True):
        assert f.tolist() == [a > 0 and alpha.sum() == a for a in alpha]
        assert t.tolist() == [a > 0 for a in alpha]


def _random_polynomial(space: ParameterSpace, degree: int, rng: np.random.Generator):
    """A polynomial of total degree <= ``degree`` in the *physical* variables, as numpoly."""
    monomials = numpoly.monomial(0, degree + 1, dimensions=space.dimension, graded=True)
    assert len(monomials) == number_of_terms(space.dimension, degree)
    return numpoly.sum(rng.normal(size=len(monomials)) * monomials, axis=0)


@pytest.mark.parametrize("kind", ["normal", "uniform"])
@settings(max_examples=6, deadline=None)
@example(dimension=2, order=3, design="latin-hypercube", seed=1)  # always one cross term of degree 3
@given(
    dimension=st.integers(1, 3),
    order=st.integers(1, 3),
    design=st.sampled_from(["srsm", "latin-hypercube", "sobol"]),
    seed=st.integers(0, 10_000),
)
def test_order_p_reproduces_a_polynomial_of_degree_p_exactly(
    kind: str, dimension: int, order: int, design: str, seed: int
) -> None:
    """Every distribution kind runs (parametrised); hypothesis varies the rest. Degree 3 already
    has every ingredient a wrong basis could get wrong (norms, the recurrence, cross terms)."""
    space = _space(kind, dimension)
    model = _random_polynomial(space, order, np.random.default_rng(seed))
    method = make_method("pce", space, order=order, design=design)
    points = method.design(seed)
    x = np.stack([points[name].values for name in space.names])
    result = method.analyze(points, xr.Dataset({"y": ("sample", model(*x), {"units": "1"})}))
    # Independent references: chaospy's moments of the physical polynomial, and the projection of
    # the model on chaospy's orthonormal basis by Gauss quadrature in the standard space.
    joint = space.chaospy_joint
    assert float(result.mean()["y"]) == pytest.approx(float(cp.E(model, joint)), abs=1e-10)
    assert float(result.var()["y"]) == pytest.approx(float(cp.Var(model, joint)), abs=1e-10, rel=1e-10)
    nodes, weights = cp.generate_quadrature(order + 1, space.standard_joint, rule="gaussian")
    expansion = cp.generate_expansion(order, space.standard_joint, normed=True)
    projected = np.asarray(expansion(*nodes)) @ (weights * model(*space.to_physical(nodes)))
    np.testing.assert_allclose(result.coefficients["y"].values, projected, atol=1e-10)
    assert float(result.loo_error()["y"]) < 1e-18


def test_one_solve_fits_every_output_and_time_step() -> None:
    space = _space("normal", 2)
    method = make_method("pce", space, order=2, samples=15)
    design = method.design(0)
    xi = space.to_standard(design)
    t = np.linspace(0, 1, 7)
    y = xi[0][:, None] * t + xi[1][:, None] ** 2
    wheel = np.stack([xi[0], -xi[0], 2 * xi[1]], axis=1)
    outputs = xr.Dataset(
        {
            "y": (("sample", "time"), y, {"units": "m"}),
            "slip": (("sample", "wheel"), wheel, {"units": "1"}),
            "z": ("sample", xi[1], {"units": "m"}),
        },
        coords={"time": t, "wheel": ["fl", "fr", "rl"]},
    )
    result = method.analyze(design, outputs)
    c = result.coefficients
    assert (
        c["y"].dims == ("term", "time") and c["slip"].dims == ("term", "wheel") and c["z"].dims == ("term",)
    )
    assert c["slip"]["wheel"].values.tolist() == ["fl", "fr", "rl"]
    # Var(xi_0 t + xi_1^2) = t^2 + 2 for independent standard normals.
    np.testing.assert_allclose(result.var()["y"].values, t**2 + 2, atol=1e-10)
    np.testing.assert_allclose(result.std()["slip"].values, [1.0, 1.0, 2.0], atol=1e-10)
    assert result.var()["y"].attrs["units"] == "(m)^2"


def test_hat_matrix_loo_equals_brute_force_leave_one_out() -> None:
    rng = np.random.default_rng(4)
    space = _space("uniform", 2)
    basis = Basis(space, 3)
    xi = space.to_standard(make_design("latin-hypercube", space, 25, seed=2))
    psi = basis.evaluate(xi)
    y = np.column_stack([np.exp(xi[0]) * np.sin(3 * xi[1]), xi[0] ** 5, rng.normal(size=25)])
    fit = fit_ols(psi, y)
    loo = np.empty_like(y)
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        loo[i] = y[i] - psi[i] @ np.linalg.lstsq(psi[keep], y[keep], rcond=None)[0]
    brute = (loo**2).sum(axis=0) / ((y - y.mean(axis=0)) ** 2).sum(axis=0)
    np.testing.assert_allclose(fit.loo_error, brute, rtol=1e-10)
    assert fit.loo_error[2] > 1.0  # noise: worse than the mean


def test_loo_is_nan_when_the_fit_interpolates() -> None:
    space = _space("normal", 1)
    xi = np.array([[-1.0, 0.0, 1.0]])
    fit = fit_ols(Basis(space, 2).evaluate(xi), np.exp(xi.T))
    assert np.isnan(fit.loo_error).all()


def test_rank_deficient_and_too_small_designs_are_refused() -> None:
    space = _space("normal", 2)
    basis = Basis(space, 2)
    same_point = np.zeros((2, 10))
    with pytest.raises(SimulationError, match="rank deficient"):
        fit_ols(basis.evaluate(same_point), np.ones((10, 1)))
    with pytest.raises(SimulationError, match="cannot fit 6 terms from 4"):
        fit_ols(basis.evaluate(np.ones((2, 4))), np.ones((4, 1)))
