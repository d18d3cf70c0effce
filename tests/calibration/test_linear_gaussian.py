"""Calibration against the closed form: a linear model, a Gaussian prior and Gaussian noise.

For ``y(t) = a + b t`` observed at times ``t_k`` with noise ``sigma``, and independent normal priors,
the posterior is normal with covariance ``(S0^-1 + A^T A / sigma^2)^-1`` and mean
``S (S0^-1 m0 + A^T y / sigma^2)`` (``A = [1, t_k]``): the sampler and the surrogate are held to it
within the chain's own Monte Carlo error.
"""

from __future__ import annotations

import numpy as np
import pytest

from uqmob.calibration.forward import fit_observed_surrogate
from uqmob.calibration.likelihood import LogPosterior, noise_bounds
from uqmob.calibration.sampling import sample_posterior
from uqmob.designs import make_design
from uqmob.parameters import ParameterSpace

TIMES = np.linspace(0.0, 5.0, 11)
PRIOR = {"a": (1.0, 0.5), "b": (-0.5, 0.3)}
SIGMA = 0.1
TRUTH = np.array([1.3, -0.65])


def _space() -> ParameterSpace:
    return ParameterSpace.from_mapping(
        {name: {"distribution": "normal", "mean": m, "std": s} for name, (m, s) in PRIOR.items()}
    )


def _observed(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return TRUTH[0] + TRUTH[1] * TIMES + SIGMA * rng.standard_normal(TIMES.size)


def _closed_form(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.column_stack([np.ones_like(TIMES), TIMES])
    m0 = np.array([m for m, _ in PRIOR.values()])
    s0 = np.diag([s**2 for _, s in PRIOR.values()])
    cov = np.linalg.inv(np.linalg.inv(s0) + a.T @ a / SIGMA**2)
    mean = cov @ (np.linalg.solve(s0, m0) + a.T @ y / SIGMA**2)
    return mean, cov


def _true_model(space: ParameterSpace):  # xi (n, 2) -> (n, 11)
    def model(xi: np.ndarray) -> np.ndarray:
        x = space.to_physical(np.atleast_2d(xi).T)
        return x[0][:, None] + x[1][:, None] * TIMES

    return model


def _physical_draws(space: ParameterSpace, samples: np.ndarray) -> np.ndarray:
    return space.to_physical(samples[:, :2].T).T


def _assert_matches(draws, mean: np.ndarray, cov: np.ndarray, space: ParameterSpace) -> None:
    x = _physical_draws(space, draws.samples)
    ess = np.asarray(draws.diagnostics["effective_sample_size"][:2])
    std = np.sqrt(np.diag(cov))
    # the chain's Monte Carlo error of each posterior mean is std / sqrt(ESS); allow 4 of them
    np.testing.assert_array_less(np.abs(x.mean(axis=0) - mean), 4 * std / np.sqrt(ess))
    # the std of a normal's sample std is about std / sqrt(2 ESS): allow 5 of them, and the correlation
    np.testing.assert_allclose(x.std(axis=0), std, rtol=5 / np.sqrt(2 * ess.min()))
    rho = cov[0, 1] / (std[0] * std[1])
    assert abs(np.corrcoef(x.T)[0, 1] - rho) < 0.05


@pytest.mark.slow
def test_surrogate_posterior_matches_the_closed_form_and_the_true_model() -> None:
    space = _space()
    y = _observed(seed=3)
    mean, cov = _closed_form(y)
    design = make_design("latin-hypercube", space, 12, seed=0)
    xi = space.to_standard(design)
    model = _true_model(space)
    surrogate = fit_observed_surrogate(space, xi, model(xi.T), order=1)
    assert np.max(surrogate.loo_mse) < 1e-20  # a linear model is a degree-1 PCE exactly
    index = np.zeros(TIMES.size, dtype=int)
    noise = np.array([SIGMA])
    on_surrogate = sample_posterior(
        LogPosterior(space, surrogate, y, index, noise, surrogate.loo_mse), np.zeros(2), walkers=16, seed=1
    )
    on_model = sample_posterior(
        LogPosterior(space, model, y, index, noise, np.zeros(TIMES.size)), np.zeros(2), walkers=16, seed=2
    )
    for draws in (on_surrogate, on_model):
        assert draws.diagnostics["converged"], draws.warning
        _assert_matches(draws, mean, cov, space)
    # the two posteriors agree with each other within their joint Monte Carlo error
    a, b = (_physical_draws(space, d.samples) for d in (on_surrogate, on_model))
    ess = np.minimum(
        on_surrogate.diagnostics["effective_sample_size"][:2],
        on_model.diagnostics["effective_sample_size"][:2],
    )
    np.testing.assert_array_less(
        np.abs(a.mean(axis=0) - b.mean(axis=0)), 4 * np.sqrt(2 / ess) * np.sqrt(np.diag(cov))
    )


def test_surrogate_error_widens_the_posterior() -> None:
    """A surrogate's LOO error enters the likelihood's variance: a worse surrogate, a wider posterior."""
    space = _space()
    y = _observed(seed=4)
    model = _true_model(space)
    index = np.zeros(TIMES.size, dtype=int)
    noise = np.array([SIGMA])
    exact = LogPosterior(space, model, y, index, noise, np.zeros(TIMES.size))
    blurred = LogPosterior(space, model, y, index, noise, np.full(TIMES.size, (3 * SIGMA) ** 2))
    narrow, wide = (
        sample_posterior(p, np.zeros(2), walkers=16, max_steps=3000, seed=5) for p in (exact, blurred)
    )
    x_narrow, x_wide = (_physical_draws(space, d.samples) for d in (narrow, wide))
    # variance sigma^2 + (3 sigma)^2 = 10 sigma^2: the likelihood part of the posterior std grows ~ sqrt(10)
    assert np.all(x_wide.std(axis=0) > 2 * x_narrow.std(axis=0))


@pytest.mark.slow
def test_inferred_noise_covers_the_true_noise() -> None:
    space = _space()
    times = np.linspace(0, 5, 101)
    rng = np.random.default_rng(11)
    y = TRUTH[0] + TRUTH[1] * times + SIGMA * rng.standard_normal(times.size)

    def model(xi: np.ndarray) -> np.ndarray:
        x = space.to_physical(np.atleast_2d(xi).T)
        return x[0][:, None] + x[1][:, None] * times

    index = np.zeros(times.size, dtype=int)
    bounds = noise_bounds(y, index)
    posterior = LogPosterior(space, model, y, index, None, np.zeros(times.size), bounds)
    draws = sample_posterior(posterior, np.array([0.0, 0.0, bounds[0].mean()]), walkers=16, seed=7)
    sigma = np.exp(draws.samples[:, 2])
    low, high = np.quantile(sigma, [0.025, 0.975])
    assert low < SIGMA < high
    assert high - low < 0.5 * SIGMA  # 101 observations pin it down
