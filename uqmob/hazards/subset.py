"""Subset simulation (Au & Beck, Probabilistic Engineering Mechanics 16, 2001) for small probabilities.

The failure event ``G(u) > 0`` in independent standard normal ``u`` is reached through nested
intermediate events ``G(u) > b_1 > ... ``, each holding a fraction ``p0`` of the previous level's
samples; the samples of each level are grown from the ``p0 N`` seeds above its threshold by the
component-wise (modified) Metropolis algorithm, all chains advanced together as arrays. The
estimate is ``p0^(m-1) * P(G > 0 | level m-1)`` and its coefficient of variation is Au & Beck's
(eq. 29 with the chain correlation factor gamma of eq. 27), summed over levels as if the levels
were independent (their recommended approximation).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SubsetResult:
    """A subset-simulation estimate.

    Attributes
    ----------
    probability, cov
        The estimate and its coefficient of variation.
    evaluations
        Calls of the limit state, in points.
    thresholds
        The intermediate thresholds ``b_i`` (the last level's is 0).
    converged
        False when ``max_levels`` ran out before the threshold reached 0 (the estimate is then an
        upper bound).
    """

    probability: float
    cov: float
    evaluations: int
    thresholds: tuple[float, ...] = field(default_factory=tuple)
    converged: bool = True


def _gamma(indicator: np.ndarray, p: float) -> float:
    """Au & Beck's correlation factor of one level's indicators, chains on rows (eq. 27)."""
    n_chains, length = indicator.shape
    if length < 2 or p <= 0 or p >= 1:
        return 0.0
    n = n_chains * length
    r0 = p * (1 - p)
    gamma = 0.0
    x = indicator.astype(float)
    for k in range(1, length):
        rk = float((x[:, : length - k] * x[:, k:]).sum()) / (n - k * n_chains) - p * p
        gamma += 2 * (1 - k * n_chains / n) * rk / r0
    return max(gamma, 0.0)


def subset_simulation(
    limit_state: Callable[[np.ndarray], np.ndarray],
    dimension: int,
    *,
    n_per_level: int = 2000,
    p0: float = 0.1,
    max_levels: int = 15,
    spread: float = 1.0,
    seed: int = 0,
) -> SubsetResult:
    """Estimate ``P(G(u) > 0)`` for ``u`` standard normal in ``dimension`` dimensions.

    Parameters
    ----------
    limit_state
        ``G``: points ``(dimension, n)`` to values ``(n,)``, vectorised.
    n_per_level
        Samples per level ``N`` (``p0 N`` chains of ``1 / p0`` states each).
    p0
        The conditional probability of each intermediate level.
    spread
        Standard deviation of the Metropolis proposal of each component.

    Examples
    --------
    >>> from scipy.stats import norm
    >>> result = subset_simulation(lambda u: u[0] - 4.0, 1, seed=1)
    >>> exact = norm.sf(4.0)
    >>> bool(abs(result.probability - exact) < 3 * result.cov * exact), result.evaluations < 10_000
    (True, True)
    """
    rng = np.random.default_rng(seed)
    n_chains = max(1, round(p0 * n_per_level))
    length = max(1, n_per_level // n_chains)
    n = n_chains * length
    u = rng.standard_normal((dimension, n))
    g = np.asarray(limit_state(u), dtype=float)
    evaluations = n
    probability = 1.0
    variance = 0.0  # sum of the levels' squared coefficients of variation
    thresholds: list[float] = []
    chains_g: np.ndarray | None = None  # the last level's values as (chain, step), for gamma
    for _ in range(max_levels):
        order = np.argsort(g)[::-1]
        threshold = 0.5 * (g[order[n_chains - 1]] + g[order[n_chains]]) if n > n_chains else g[order[-1]]
        if threshold >= 0 or not np.isfinite(threshold):
            fraction = float(np.mean(g > 0))
            variance += _level_cov2(fraction, n, chains_g, 0.0)
            thresholds.append(0.0)
            return SubsetResult(
                probability * fraction, float(np.sqrt(variance)), evaluations, tuple(thresholds)
            )
        # the fraction above the threshold is p0 by construction (ties aside)
        fraction = float(np.mean(g > threshold))
        variance += _level_cov2(fraction, n, chains_g, threshold)
        probability *= fraction
        thresholds.append(float(threshold))
        seeds = order[:n_chains]
        state, state_g = u[:, seeds].copy(), g[seeds].copy()
        states = np.empty((dimension, n_chains, length))
        values = np.empty((n_chains, length))
        states[:, :, 0], values[:, 0] = state, state_g
        for step in range(1, length):
            candidate = state + spread * rng.standard_normal(state.shape)
            # component-wise Metropolis with the standard normal as target
            ratio = np.exp(0.5 * (state**2 - candidate**2))
            keep = rng.random(state.shape) < np.minimum(1.0, ratio)
            candidate = np.where(keep, candidate, state)
            moved = keep.any(axis=0)
            g_candidate = state_g.copy()
            if moved.any():
                g_candidate[moved] = np.asarray(limit_state(candidate[:, moved]), dtype=float)
                evaluations += int(moved.sum())
            accept = moved & (g_candidate > threshold)
            state = np.where(accept, candidate, state)
            state_g = np.where(accept, g_candidate, state_g)
            states[:, :, step], values[:, step] = state, state_g
        u = states.reshape(dimension, n)
        g = values.reshape(n)
        chains_g = values
    fraction = float(np.mean(g > 0))
    return SubsetResult(
        probability * fraction, float(np.sqrt(variance)), evaluations, tuple(thresholds), converged=False
    )


def _level_cov2(fraction: float, n: int, chains_g: np.ndarray | None, threshold: float) -> float:
    """Squared coefficient of variation of one level's conditional probability."""
    if fraction <= 0:
        return np.inf
    base = (1 - fraction) / (fraction * n)
    if chains_g is None:  # the first level is plain Monte Carlo
        return base
    return base * (1 + _gamma(chains_g > threshold, fraction))
