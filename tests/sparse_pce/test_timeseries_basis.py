"""One sparse basis for a whole time series, chosen on its Karhunen-Loeve components."""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import Basis
from uqmob.pce.sparse import fit_lars
from uqmob.pce.timeseries import fit_shared, kl_scores

#: Corrected LOO bound per time step for the smooth series below (its truncation error is ~1e-6).
LOO_BOUND = 1e-3

SPACE = ParameterSpace.from_mapping(
    {f"x{i}": {"distribution": "uniform", "lower": -1.0, "upper": 1.0} for i in range(4)}
)


def _series(xi: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A travelled distance whose speed and slow-down depend smoothly on the inputs."""
    speed = 1 + 0.3 * xi[0] + 0.1 * xi[1] * xi[2]
    return (
        np.outer(speed, t) - np.outer(0.2 * np.exp(0.5 * xi[3]), t**2) + 0.05 * xi[1][:, None] * np.sin(6 * t)
    )


def _design(n: int, seed: int) -> np.ndarray:
    return SPACE.from_unit_cube(qmc.LatinHypercube(d=4, rng=np.random.default_rng(seed)).random(n).T)


def test_one_basis_fits_every_step_with_small_loo_and_predicts_new_runs() -> None:
    t = np.linspace(0.0, 1.0, 600)
    xi = _design(120, seed=0)
    y = _series(xi, t)
    basis = Basis(SPACE, 5)
    fit = fit_shared(basis.evaluate(xi), y)
    # One basis: every time step keeps the same terms.
    assert (fit.kept == fit.kept[:, :1]).all()
    assert 1 < fit.kept[:, 0].sum() < basis.n_terms
    # t = 0 is the same for every run: no LOO error there, a small one at every other step.
    assert np.isnan(fit.loo_error[0])
    assert np.nanmax(fit.loo_error) < LOO_BOUND
    # The LOO error tells the truth: the error on new runs is as small.
    xi_new = _design(2000, seed=1)
    truth = _series(xi_new, t)
    prediction = basis.evaluate(xi_new) @ fit.coefficients
    relative = ((prediction - truth) ** 2).mean(axis=0)[1:] / truth.var(axis=0)[1:]
    assert relative.max() < LOO_BOUND
    assert relative.max() < 10 * np.nanmax(fit.loo_error)


def test_shared_basis_agrees_with_per_step_sparse_fits() -> None:
    t = np.linspace(0.1, 1.0, 5)
    xi = _design(120, seed=2)
    y = _series(xi, t)
    psi = Basis(SPACE, 5).evaluate(xi)
    shared, per_step = fit_shared(psi, y), fit_lars(psi, y)
    np.testing.assert_allclose(shared.coefficients[0], per_step.coefficients[0], rtol=1e-4)
    variance = lambda c: (c[1:] ** 2).sum(axis=0)  # noqa: E731
    np.testing.assert_allclose(variance(shared.coefficients), variance(per_step.coefficients), rtol=1e-3)


def test_kl_scores_find_the_number_of_independent_shapes() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 300)
    amplitudes = rng.normal(size=(50, 3))
    shapes = np.stack([np.sin(np.pi * t), t**2, np.cos(3 * t)])
    assert kl_scores(amplitudes @ shapes).shape == (50, 3)
    assert kl_scores(np.ones((50, 300))).shape == (50, 0)
