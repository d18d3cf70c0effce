"""Drawing the posterior: emcee's affine-invariant ensemble sampler, run until it has converged.

The walkers start in a small ball around the posterior's mode (found by Nelder-Mead from the
prior's centre), and the chain grows in blocks until, after its burn-in, it is :attr:`target`
integrated autocorrelation times long for every coordinate (Goodman & Weare 2010; emcee's
estimator, Sokal's automatic window) and the estimate of that time has settled (changed by less
than 5 % over the last block), or until ``max_steps``. The burn-in is two autocorrelation times (at
least a tenth of the chain); the rest is thinned by half an autocorrelation time. The effective
sample size is ``walkers x kept steps / tau`` per coordinate.

A chain that stops short of the target says so (:attr:`EnsembleDraws.warning`): its intervals
are then less certain than they look.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize

#: Steps between two convergence checks.
BLOCK_STEPS = 500
#: The autocorrelation time has settled when a block changed its estimate by less than this fraction.
SETTLED = 0.05


@dataclass(frozen=True)
class EnsembleDraws:
    """The posterior draws of one chain and how far to trust them.

    Attributes
    ----------
    samples
        ``(n, dim)`` draws after burn-in and thinning, walkers flattened.
    log_probability
        ``(n,)`` log posterior of each draw.
    diagnostics
        ``steps``, ``walkers``, ``burn_in``, ``thin``, ``autocorrelation_time`` (per coordinate),
        ``effective_sample_size`` (per coordinate), ``acceptance_fraction``, ``converged``,
        ``target_autocorrelation_times``.
    warning
        Why the chain should not be fully trusted, or ``""``.
    chain
        ``(steps, walkers, dim)``: the whole chain, burn-in included (for trace plots).
    """

    samples: np.ndarray
    log_probability: np.ndarray
    diagnostics: dict[str, Any] = field(default_factory=dict)
    warning: str = ""
    chain: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 0)))


def burn_in_steps(tau: float, steps: int) -> int:
    """Steps dropped at the start: two autocorrelation times, and at least a tenth of the chain."""
    return int(max(2 * tau, 0.1 * steps)) if np.isfinite(tau) else steps // 2


def find_mode(log_probability: Callable[[np.ndarray], np.ndarray], start: np.ndarray) -> np.ndarray:
    """The posterior's mode, by Nelder-Mead from ``start`` (the start itself if that fails)."""

    def negative(theta: np.ndarray) -> float:
        value = float(log_probability(theta[None, :])[0])
        return -value if np.isfinite(value) else 1e300

    result = scipy.optimize.minimize(
        negative, start, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-8, "maxiter": 4000}
    )
    return np.asarray(result.x if np.isfinite(result.fun) and result.fun < negative(start) else start)


def sample_posterior(
    log_probability: Callable[[np.ndarray], np.ndarray],
    start: np.ndarray,
    *,
    walkers: int = 32,
    max_steps: int = 20000,
    target: float = 50.0,
    seed: int = 0,
) -> EnsembleDraws:
    """Run the ensemble sampler from a ball around the mode near ``start`` until converged.

    Examples
    --------
    >>> # a correlated 2-D Gaussian: the draws recover its mean and covariance
    >>> cov = np.array([[1.0, 0.8], [0.8, 1.0]]); inv = np.linalg.inv(cov)
    >>> def log_p(theta):
    ...     d = theta - np.array([1.0, -1.0])
    ...     return -0.5 * np.einsum("ni,ij,nj->n", d, inv, d)
    >>> draws = sample_posterior(log_p, np.zeros(2), walkers=16, max_steps=6000, seed=1)
    >>> np.round(draws.samples.mean(axis=0), 1).tolist(), draws.diagnostics["converged"]
    ([1.0, -1.0], True)
    """
    import emcee

    rng = np.random.default_rng(seed)
    dim = start.size
    mode = find_mode(log_probability, np.asarray(start, dtype=float))
    initial = _initial_ball(log_probability, mode, walkers, rng)
    sampler = emcee.EnsembleSampler(walkers, dim, log_probability, vectorize=True)
    sampler.random_state = np.random.RandomState(int(rng.integers(2**31))).get_state()
    state: Any = initial
    previous_tau = np.full(dim, np.inf)
    converged = False
    tau = np.full(dim, np.nan)
    while sampler.iteration < max_steps:
        state = sampler.run_mcmc(state, min(BLOCK_STEPS, max_steps - sampler.iteration), progress=False)
        tau = np.asarray(sampler.get_autocorr_time(tol=0), dtype=float)
        settled = np.all(np.abs(previous_tau - tau) < SETTLED * tau)
        kept = sampler.iteration - burn_in_steps(float(tau.max()), sampler.iteration)
        if np.all(np.isfinite(tau)) and kept >= target * tau.max() and settled:
            converged = True
            break
        previous_tau = tau
    steps = sampler.iteration
    tau_max = float(np.nanmax(tau)) if np.any(np.isfinite(tau)) else float(steps)
    burn_in = burn_in_steps(tau_max, steps)
    thin = max(1, int(tau_max / 2))
    chain = sampler.get_chain(discard=burn_in, thin=thin, flat=True)
    log_prob = sampler.get_log_prob(discard=burn_in, thin=thin, flat=True)
    kept = steps - burn_in
    ess = walkers * kept / np.where(np.isfinite(tau) & (tau > 0), tau, np.inf)
    diagnostics = {
        "steps": int(steps),
        "walkers": int(walkers),
        "burn_in": burn_in,
        "thin": thin,
        "autocorrelation_time": [float(t) for t in tau],
        "effective_sample_size": [float(e) for e in ess],
        "acceptance_fraction": float(np.mean(sampler.acceptance_fraction)),
        "converged": bool(converged),
        "target_autocorrelation_times": float(target),
    }
    warning = ""
    if not converged:
        warning = (
            f"the chain stopped at max_steps = {max_steps} after {steps / tau_max:.0f} autocorrelation "
            f"times (target {target:g}; tau = {tau_max:.0f} steps): intervals are less certain than "
            "they look; raise [calibration].max_steps"
        )
    return EnsembleDraws(chain, log_prob, diagnostics, warning, sampler.get_chain())


def _initial_ball(
    log_probability: Callable[[np.ndarray], np.ndarray],
    mode: np.ndarray,
    walkers: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Walkers scattered around ``mode``, every one at a finite log posterior."""
    scale = 1e-2
    for _ in range(50):
        ball = mode + scale * rng.standard_normal((walkers, mode.size))
        finite = np.isfinite(log_probability(ball))
        if finite.all():
            return ball
        scale /= 2
    raise ValueError("calibration: no finite log posterior near the mode to start the walkers from")
