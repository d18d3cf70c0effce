"""Test functions with analytic moments and Sobol indices, and designs, for the sparse PCE tests.

The Ishigami function and its exact statistics come from :mod:`uqmob_analytic.functions` (shared
with the benchmark); the two others are specific to these tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import Basis
from uqmob.pce.statistics import sobol_indices
from uqmob_analytic import functions


@dataclass(frozen=True)
class Analytic:
    space: ParameterSpace
    model: Callable[[np.ndarray], np.ndarray]  # physical points (d, n) -> (n,)
    mean: float
    std: float
    first: np.ndarray
    total: np.ndarray
    absent: Callable[[np.ndarray], np.ndarray]  # multi-indices -> terms the function does not contain

    def design(self, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Standard points ``(d, n)`` of a Latin hypercube and the model's values there."""
        u = qmc.LatinHypercube(d=self.space.dimension, rng=np.random.default_rng(seed)).random(n).T
        xi = self.space.from_unit_cube(u)
        return xi, self.model(self.space.to_physical(xi))

    def errors(self, basis: Basis, coefficients: np.ndarray) -> dict[str, float]:
        """Largest Sobol index error, and mean and std errors relative to the true std."""
        deterministic = np.array([False])
        first = sobol_indices(coefficients, basis.first_order_mask(), deterministic)[:, 0]
        total = sobol_indices(coefficients, basis.total_order_mask(), deterministic)[:, 0]
        std = float(np.sqrt((coefficients[1:, 0] ** 2).sum()))
        return {
            "sobol": float(max(np.abs(first - self.first).max(), np.abs(total - self.total).max())),
            "mean": abs(float(coefficients[0, 0]) - self.mean) / self.std,
            "std": abs(std - self.std) / self.std,
        }


def ishigami() -> Analytic:
    """Three uniform inputs on [-pi, pi]."""
    space = ParameterSpace.from_mapping(functions.ishigami_inputs())
    exact = functions.ishigami_statistics()

    def absent(alpha: np.ndarray) -> np.ndarray:
        # x2 enters only through sin(x2)^2, alone; x3 only through x3^4 sin(x1).
        on = alpha > 0
        return (on[:, 1] & (on[:, 0] | on[:, 2])) | (on[:, 2] & ~on[:, 0])

    return Analytic(space, functions.ishigami, exact.mean, exact.std, exact.first, exact.total, absent)


def mixed_normal() -> Analytic:
    """``sin(x0) + 0.5 x1^2 x2 + exp(0.5 x3)`` of five standard normals (x4 inert).

    ``Var sin(x0) = (1 - e^-2) / 2``; ``0.5 x1^2 x2`` has variance 0.75, of which 0.25 is x2's
    first-order part (``E[.|x2] = 0.5 x2``) and 0.5 the x1-x2 interaction; ``Var exp(0.5 x3) =
    e^{1/4} (e^{1/4} - 1)``; the mean is ``e^{1/8}``.
    """
    space = ParameterSpace.from_mapping(
        {f"x{i}": {"distribution": "normal", "mean": 0.0, "std": 1.0} for i in range(5)}
    )
    v0 = (1 - np.exp(-2.0)) / 2
    v3 = np.exp(0.25) * (np.exp(0.25) - 1)
    variance = v0 + 0.75 + v3

    def model(x: np.ndarray) -> np.ndarray:
        return np.sin(x[0]) + 0.5 * x[1] ** 2 * x[2] + np.exp(0.5 * x[3])

    def absent(alpha: np.ndarray) -> np.ndarray:
        # x4 is inert, and the only interaction is between x1 and x2.
        on = alpha > 0
        return on[:, 4] | ((on.sum(axis=1) > 1) & on[:, [0, 3, 4]].any(axis=1))

    return Analytic(
        space,
        model,
        float(np.exp(0.125)),
        float(np.sqrt(variance)),
        np.array([v0, 0.0, 0.25, v3, 0.0]) / variance,
        np.array([v0, 0.5, 0.75, v3, 0.0]) / variance,
        absent,
    )


def additive_sines() -> Analytic:
    """``sum_i c_i s_i(x_i) + 0.5 s_0 s_1 + 0.4 s_2 s_5`` of 4 uniforms on [-1, 1] and 4 standard normals.

    ``s_i = sin(pi x_i / 2)`` for the uniforms (``x0..x3``), ``sin(x_i)`` for the normals; each
    ``s_i`` has mean 0 and variance ``v_i`` = ``1/2``, resp. ``(1 - e^-2) / 2``. The mean is 0, the
    variance ``sum c_i^2 v_i + 0.25 v_0 v_1 + 0.16 v_2 v_5``; first-order indices ``c_i^2 v_i / Var``,
    total ones add the two interactions. Smooth but of high degree in each input, with only two
    interactions: what a sparse basis is for. Every ``s_i`` is odd, so terms with an even non-zero
    degree, and interactions other than (0, 1) and (2, 5), are absent.
    """
    c = np.array([1.0, 0.8, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1])
    uniform = {"distribution": "uniform", "lower": -1.0, "upper": 1.0}
    normal = {"distribution": "normal", "mean": 0.0, "std": 1.0}
    space = ParameterSpace.from_mapping({f"x{i}": uniform if i < 4 else normal for i in range(8)})
    is_uniform = np.arange(8) < 4
    v = np.where(is_uniform, 0.5, (1 - np.exp(-2.0)) / 2)

    def model(x: np.ndarray) -> np.ndarray:
        s = np.where(is_uniform[:, None], np.sin(np.pi * x / 2), np.sin(x))
        return c @ s + 0.5 * s[0] * s[1] + 0.4 * s[2] * s[5]

    def absent(alpha: np.ndarray) -> np.ndarray:
        on = alpha > 0
        pair = on.sum(axis=1) == 2
        allowed = pair & ((on[:, 0] & on[:, 1]) | (on[:, 2] & on[:, 5]))
        return ((alpha % 2 == 0) & on).any(axis=1) | ((on.sum(axis=1) > 1) & ~allowed)

    first = c**2 * v
    interactions = np.array([0.25 * v[0] * v[1], 0.16 * v[2] * v[5]])
    variance = float(first.sum() + interactions.sum())
    total = first.copy()
    total[[0, 1]] += interactions[0]
    total[[2, 5]] += interactions[1]
    return Analytic(space, model, 0.0, float(np.sqrt(variance)), first / variance, total / variance, absent)
