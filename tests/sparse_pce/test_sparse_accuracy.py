"""Sparse PCE against plain least squares on functions with known moments and Sobol indices.

Tolerances (stated per case in ``CASES``, and checked against what OLS can do with the same
runs): Sobol indices, and mean and standard deviation relative to the true standard deviation.
Each case is run on 2 Latin hypercube designs; OLS is given every total degree the runs can
support (terms < runs), and its best is still outside the tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from analytic_cases import Analytic, additive_sines, ishigami, mixed_normal

from uqmob.errors import SimulationError
from uqmob.pce.adaptive import choose_degree
from uqmob.pce.basis import Basis, number_of_terms
from uqmob.pce.fit import fit_ols
from uqmob.pce.sparse import fit_lars, fit_omp

#: name -> (function, runs, largest candidate degree, q_norm, tolerance on Sobol indices and moments)
CASES = {
    "ishigami-3-uniform": (ishigami, 150, 14, 1.0, 5e-3),
    "mixed-5-normal": (mixed_normal, 200, 8, 1.0, 2e-3),
    # Degree 9 in 8 inputs is 24310 terms; the hyperbolic set (q = 0.5) keeps 353.
    "additive-8-mixed": (additive_sines, 150, 9, 0.5, 5e-3),
}


def _best_ols(case: Analytic, xi: np.ndarray, y: np.ndarray) -> dict[str, float]:
    best = {"sobol": np.inf, "mean": np.inf, "std": np.inf}
    degree = 1
    while number_of_terms(case.space.dimension, degree) < y.size - 1:
        basis = Basis(case.space, degree)
        try:
            err = case.errors(basis, fit_ols(basis.evaluate(xi), y[:, None]).coefficients)
        except SimulationError:
            break
        best = {k: min(best[k], err[k]) for k in best}
        degree += 1
    return best


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("fit", [fit_lars, fit_omp], ids=["lars", "omp"])
def test_sparse_pce_meets_a_tolerance_that_ols_misses_with_the_same_runs(name: str, fit) -> None:
    make, n, max_degree, q_norm, tol = CASES[name]
    case = make()
    basis = Basis(case.space, max_degree)
    for seed in (100, 101):
        xi, y = case.design(n, seed)
        choice = choose_degree(basis.evaluate(xi), basis.multi_indices, y[:, None], fit, q_norm=q_norm)
        sparse = case.errors(basis, choice.fit.coefficients)
        assert sparse["sobol"] < tol, (seed, sparse, choice.degree)
        assert sparse["mean"] < tol and sparse["std"] < tol, (seed, sparse)
        ols = _best_ols(case, xi, y)
        assert ols["sobol"] > tol, (seed, ols)
        # The kept terms carry the function's structure: terms it does not contain hold no variance.
        c = choice.fit.coefficients[:, 0]
        assert (c[case.absent(basis.multi_indices)] ** 2).sum() < 1e-3 * (c[1:] ** 2).sum()
        assert choice.fit.kept.sum() < basis.n_terms


def test_corrected_loo_ranks_degrees_like_an_independent_validation_sample() -> None:
    case = ishigami()
    xi, y = case.design(150, seed=7)
    xi_val, y_val = case.design(4000, seed=8)
    basis = Basis(case.space, 13)
    psi, psi_val = basis.evaluate(xi), basis.evaluate(xi_val)
    degree_of_term = basis.multi_indices.sum(axis=1)
    loo, validation = [], []
    degrees = range(3, 14)
    for degree in degrees:
        columns = degree_of_term <= degree
        fit = fit_lars(psi[:, columns], y[:, None])
        loo.append(fit.loo_error[0])
        residual = y_val - psi_val[:, columns] @ fit.coefficients[:, 0]
        validation.append(np.mean(residual**2) / np.var(y_val))
    rank_loo, rank_val = np.argsort(np.argsort(loo)), np.argsort(np.argsort(validation))
    spearman = np.corrcoef(rank_loo, rank_val)[0, 1]
    assert spearman > 0.9, (np.round(loo, 6), np.round(validation, 6))
    # The degree LOO would pick is (near) the best on fresh data, and LOO is on the right scale.
    picked = int(np.argmin(loo))
    assert validation[picked] < 2 * min(validation)
    assert 0.2 < loo[picked] / validation[picked] < 5
