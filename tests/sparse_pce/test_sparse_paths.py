"""The building blocks of sparse PCE: corrected LOO by brute force, exact recovery, agreement of paths."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import lars_path, orthogonal_mp

from uqmob.pce.fit import fit_ols
from uqmob.pce.lar import lar_order
from uqmob.pce.sparse import (
    _centred_unit,
    correction_factor,
    fit_lars,
    fit_omp,
    hyperbolic_mask,
    nested_loo,
    omp_order,
)
from uqmob.pce.timeseries import simultaneous_omp_order


def _legendre_design(n: int, degree: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal Legendre design of one uniform input, and the points."""
    x = np.random.default_rng(seed).uniform(-1, 1, n)
    return np.polynomial.legendre.legvander(x, degree) * np.sqrt(2 * np.arange(degree + 1) + 1), x


def _brute_force_loo(psi: np.ndarray, y: np.ndarray) -> float:
    residuals = []
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        c, *_ = np.linalg.lstsq(psi[keep], y[keep], rcond=None)
        residuals.append(y[i] - psi[i] @ c)
    return float(np.sum(np.square(residuals)) / np.sum((y - y.mean()) ** 2))


def test_nested_loo_matches_refitting_without_each_run_for_every_prefix() -> None:
    psi, x = _legendre_design(25, 6, seed=3)
    y = np.exp(x) + 0.05 * np.random.default_rng(4).normal(size=25)
    plain = nested_loo(psi, y[:, None], corrected=False)[:, 0]
    brute = [_brute_force_loo(psi[:, :k], y) for k in range(1, 8)]
    np.testing.assert_allclose(plain, brute, rtol=1e-9)
    # The last prefix is the full OLS fit: same LOO as the UQ layer's hat-matrix formula.
    assert plain[-1] == pytest.approx(float(fit_ols(psi, y[:, None]).loo_error[0]), rel=1e-10)


def test_correction_factor_uses_the_trace_of_each_prefix_inverse_gram() -> None:
    psi, x = _legendre_design(30, 5, seed=5)
    y = np.sin(2 * x)[:, None]
    ratio = nested_loo(psi, y)[:, 0] / nested_loo(psi, y, corrected=False)[:, 0]
    expected = [
        correction_factor(30, np.array(k), np.array(np.trace(np.linalg.inv(psi[:, :k].T @ psi[:, :k]))))
        for k in range(1, 7)
    ]
    np.testing.assert_allclose(ratio, np.ravel(expected), rtol=1e-9)
    assert np.all(np.diff(ratio) > 0)  # more terms, more penalty


@pytest.mark.parametrize("fit", [fit_lars, fit_omp], ids=["lars", "omp"])
def test_an_exactly_sparse_polynomial_is_recovered_from_fewer_runs_than_candidates(fit) -> None:
    rng = np.random.default_rng(7)
    n, p = 40, 120
    psi = np.column_stack([np.ones(n), rng.normal(size=(n, p - 1))])
    true = np.zeros(p)
    true[[0, 5, 17, 60, 99]] = [1.0, 2.0, -1.5, 0.7, 0.3]
    result = fit(psi, (psi @ true)[:, None])
    kept = set(result.kept[:, 0].nonzero()[0].tolist())
    if fit is fit_omp:
        assert kept == {0, 5, 17, 60, 99}
    else:
        # LAR may activate a wrong term before the last true one (here 11 before 99); the exact
        # prefix then carries it with a zero coefficient.
        assert {0, 5, 17, 60, 99} <= kept and len(kept) <= 6
    np.testing.assert_allclose(result.coefficients[:, 0], true, atol=1e-10)
    assert result.loo_error[0] < 1e-20


def test_each_column_gets_its_own_terms_and_a_constant_column_is_only_its_mean() -> None:
    psi, _ = _legendre_design(40, 8, seed=1)
    y = np.column_stack([psi[:, 2] * 3.0, np.full(40, 5.0), psi[:, 1] - psi[:, 4]])
    fit = fit_lars(psi, y)
    assert fit.kept[:, 0].nonzero()[0].tolist() == [0, 2]
    assert fit.kept[:, 1].nonzero()[0].tolist() == [0]
    assert fit.kept[:, 2].nonzero()[0].tolist() == [0, 1, 4]
    assert fit.coefficients[0, 1] == pytest.approx(5.0) and np.isnan(fit.loo_error[1])
    assert np.all(fit.coefficients[~fit.kept] == 0)


def test_simultaneous_omp_on_one_column_is_sklearn_omp() -> None:
    rng = np.random.default_rng(11)
    psi = np.column_stack([np.ones(60), rng.normal(size=(60, 30))])
    x, _ = _centred_unit(psi)
    z = np.sin(psi[:, 1]) + psi[:, 2] * psi[:, 3]
    z = z - z.mean()
    sklearn_order = omp_order(x, z, 15)
    assert simultaneous_omp_order(x, z[:, None], 15).tolist() == sklearn_order.tolist()
    # And sklearn's own final coefficients use exactly those atoms.
    coef = orthogonal_mp(x, z, n_nonzero_coefs=15)
    assert set(np.flatnonzero(coef)) == set(sklearn_order.tolist())


def test_hyperbolic_truncation_keeps_univariate_terms_and_drops_high_interactions() -> None:
    alpha = np.array([[a, b] for a in range(5) for b in range(5) if a + b <= 4])
    total = hyperbolic_mask(alpha, 4, q_norm=1.0)
    hyperbolic = hyperbolic_mask(alpha, 4, q_norm=0.5)
    assert total.all()
    univariate = (alpha == 0).any(axis=1)
    assert hyperbolic[univariate].all()
    assert alpha[~hyperbolic].tolist() == [[1, 2], [1, 3], [2, 1], [2, 2], [3, 1]]
    with pytest.raises(ValueError, match="q_norm"):
        hyperbolic_mask(alpha, 4, q_norm=1.5)


def test_lar_on_orthogonal_columns_enters_terms_by_the_size_of_their_coefficient() -> None:
    q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(50, 8)))
    coefficients = np.array([0.3, -2.0, 0.05, 1.1, -0.7, 0.0, 0.9, -1.6])
    order = lar_order(q, q @ coefficients, 8, first=None)
    assert order.tolist() == np.argsort(-np.abs(coefficients))[:7].tolist()  # the zero never enters


def test_lar_follows_scikit_learns_path_on_a_well_conditioned_design() -> None:
    rng = np.random.default_rng(6)
    x = rng.normal(size=(80, 12))
    y = x @ rng.normal(size=12) + 0.1 * rng.normal(size=80)
    _, active, _ = lars_path(x, y, method="lar", max_iter=10, return_path=False)
    assert lar_order(x, y, 10, first=None).tolist() == list(active)
