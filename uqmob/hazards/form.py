"""FORM: the first-order reliability method on a limit state in standard normal space.

The design point ``u*`` is the failing point nearest the origin, found by minimising ``|u|^2 / 2``
subject to ``G(u) = 0`` (scipy's SLSQP, finite-difference gradients); ``beta = |u*|`` and
``P ~ Phi(-beta)`` (``Phi(beta)`` when the origin itself fails). Exact for a linear limit state;
for a curved one it is off by the curvature at ``u*``, and a limit state with several failure
regions (two obstacles either side) is seen only through the nearest one. Trust it as an order of
magnitude and for its design point -- the most likely way to fail -- next to subset simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats


@dataclass(frozen=True)
class FormResult:
    """``beta``, the FORM probability, the design point ``u`` and the limit-state calls."""

    beta: float
    probability: float
    design_point: np.ndarray
    evaluations: int
    converged: bool


def form(
    limit_state: Callable[[np.ndarray], np.ndarray], start: np.ndarray, *, max_iterations: int = 100
) -> FormResult:
    """FORM from the starting point ``start`` (best: a failing point near the origin).

    Examples
    --------
    >>> result = form(lambda u: u[0] + u[1] - 4.0, np.array([3.0, 3.0]))
    >>> round(result.beta, 6), round(float(result.probability / stats.norm.sf(4 / np.sqrt(2))), 6)
    (2.828427, 1.0)
    """
    calls = 0

    def g(u: np.ndarray) -> float:
        nonlocal calls
        calls += 1
        return float(np.asarray(limit_state(np.asarray(u, dtype=float)[:, None]))[0])

    origin_fails = g(np.zeros_like(start, dtype=float)) > 0
    solution = optimize.minimize(
        lambda u: 0.5 * float(u @ u),
        np.asarray(start, dtype=float),
        jac=lambda u: u,
        constraints=[{"type": "eq", "fun": g}],
        method="SLSQP",
        options={"maxiter": max_iterations, "ftol": 1e-10},
    )
    u = np.asarray(solution.x, dtype=float)
    beta = float(np.linalg.norm(u))
    probability = float(stats.norm.cdf(beta) if origin_fails else stats.norm.sf(beta))
    converged = bool(solution.success) and abs(g(u)) < 1e-6 * max(1.0, beta)
    return FormResult(beta, probability, u, calls, converged)
