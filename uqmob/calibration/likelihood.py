"""The log posterior of a calibration, in the standard space of the study's inputs.

The chain moves in ``xi``, the standard variables of :class:`uqmob.parameters.ParameterSpace`
(``x = mean + std xi`` for a normal input): the prior is then the product of the standard
densities, every input has the same scale for the sampler, and the PCE basis is evaluated where
it was built. With inferred noise the chain also carries ``log sigma_k`` of each observed output.

``log p(xi | y) = log p(xi) - 1/2 sum_j [ (y_j - f_j(xi))^2 / v_j + log(2 pi v_j) ]`` with
``v_j = sigma_{k(j)}^2 + s_j^2``: the noise variance of the output ``k(j)`` the observation ``j``
belongs to, plus the surrogate's mean squared error ``s_j^2`` at that value.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uqmob.parameters import ParameterSpace

#: Range of an inferred noise standard deviation, as multiples of the spread of its observations.
NOISE_RANGE = (1e-6, 10.0)


def log_prior_standard(space: ParameterSpace, xi: np.ndarray) -> np.ndarray:
    """Log density of the independent standard variables at ``xi`` of shape ``(n, d)`` (-inf outside)."""
    xi = np.atleast_2d(xi)
    total = np.zeros(xi.shape[0])
    for i, parameter in enumerate(space.parameters):
        if parameter.distribution in ("normal", "lognormal"):
            total += -0.5 * xi[:, i] ** 2 - 0.5 * math.log(2 * math.pi)
        else:
            with np.errstate(divide="ignore"):
                total += np.log(np.asarray(parameter.standard.pdf(xi[:, i]), dtype=float))
    return total


@dataclass(frozen=True)
class LogPosterior:
    """``theta (n, d [+ k]) -> log posterior (n,)``, vectorised over the ensemble's walkers.

    Attributes
    ----------
    space
        The prior.
    forward
        ``xi (n, d) -> (n, n_observations)``: the surrogate (or the true model).
    observed
        ``(n_observations,)``.
    output_index
        Which observed output each observation belongs to (``0 .. k-1``).
    noise_std
        ``(k,)`` fixed noise standard deviations, or None to infer them.
    model_variance
        ``(n_observations,)`` the forward model's own error variance (the surrogate's LOO error).
    noise_bounds
        ``(k, 2)`` bounds of each inferred ``log sigma_k``.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "normal", "mean": 0, "std": 1}})
    >>> one = np.array([1.0])
    >>> post = LogPosterior(space, lambda xi: xi, one, np.array([0]), one, np.zeros(1))
    >>> # prior N(0, 1) and one observation 1 with unit noise: the posterior is N(1/2, 1/2)
    >>> bool(np.isclose(post(np.array([[0.5]]))[0] - post(np.array([[0.0]]))[0], 0.25))
    True
    """

    space: ParameterSpace
    forward: Callable[[np.ndarray], np.ndarray]
    observed: np.ndarray
    output_index: np.ndarray
    noise_std: np.ndarray | None
    model_variance: np.ndarray
    noise_bounds: np.ndarray | None = None

    @property
    def dimension(self) -> int:
        extra = 0 if self.noise_std is not None else int(self.output_index.max()) + 1
        return self.space.dimension + extra

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        d = self.space.dimension
        xi = theta[:, :d]
        log_p = log_prior_standard(self.space, xi)
        if self.noise_std is None:
            assert self.noise_bounds is not None
            log_sigma = theta[:, d:]
            inside = np.all(
                (log_sigma >= self.noise_bounds[:, 0]) & (log_sigma <= self.noise_bounds[:, 1]), axis=1
            )
            log_p = np.where(inside, log_p, -np.inf)
            noise_var = np.exp(2 * log_sigma)[:, self.output_index]
        else:
            noise_var = np.broadcast_to(
                self.noise_std[self.output_index] ** 2, (theta.shape[0], self.observed.size)
            )
        finite = np.isfinite(log_p)
        if not finite.any():
            return log_p
        predicted = np.asarray(self.forward(xi[finite]), dtype=float)
        variance = noise_var[finite] + self.model_variance
        residual = self.observed - predicted
        log_likelihood = -0.5 * np.sum(residual**2 / variance + np.log(2 * math.pi * variance), axis=1)
        out = np.full(theta.shape[0], -np.inf)
        out[finite] = log_p[finite] + np.where(np.isfinite(log_likelihood), log_likelihood, -np.inf)
        return out


def noise_bounds(observed: np.ndarray, output_index: np.ndarray) -> np.ndarray:
    """Bounds of each inferred ``log sigma_k``: :data:`NOISE_RANGE` times its observations' spread."""
    k = int(output_index.max()) + 1
    bounds = np.empty((k, 2))
    for j in range(k):
        values = observed[output_index == j]
        spread = float(np.std(values)) or float(np.max(np.abs(values))) or 1.0
        bounds[j] = np.log(NOISE_RANGE[0] * spread), np.log(NOISE_RANGE[1] * spread)
    return bounds
