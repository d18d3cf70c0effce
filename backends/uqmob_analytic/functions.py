"""Test functions with exact mean, variance and Sobol indices, one definition for tests and benchmarks.

Each function takes its inputs stacked on the first axis, ``x`` of shape ``(d, ...)``, and comes with
the distribution of its inputs (:func:`ishigami_inputs` and friends: mappings for
:meth:`uqmob.parameters.ParameterSpace.from_mapping`) and its exact statistics under that
distribution as functions of the parameters (:class:`ExactStatistics`).

- **Ishigami** (Ishigami & Homma 1990): ``sin x1 + a sin^2 x2 + b x3^4 sin x1``, ``x_i ~ U(-pi, pi)``.
  ``V_1 = (1 + b pi^4 / 5)^2 / 2``, ``V_2 = a^2 / 8``, ``V_13 = b^2 pi^8 (1/18 - 1/50)``; x3 acts
  only through its interaction with x1.
- **Sobol' g function**: ``prod_i (|4 x_i - 2| + a_i) / (1 + a_i)``, ``x_i ~ U(0, 1)``. Every factor
  has mean 1 and variance ``V_i = 1 / (3 (1 + a_i)^2)``, so ``Var = prod_i (1 + V_i) - 1``,
  ``S_i = V_i / Var`` and ``S_Ti = V_i prod_{j != i} (1 + V_j) / Var``. Small ``a_i``: important input;
  the kink at 1/2 makes it hard for polynomials.
- **exp-linear**: ``exp(sum_i a_i x_i)``, ``x_i ~ N(0, 1)``, lognormal. With ``s = |a|^2``: mean
  ``e^{s/2}``, ``Var = e^s (e^s - 1)``, ``S_i = (e^{a_i^2} - 1) / (e^s - 1)`` and
  ``S_Ti = 1 - (e^{s - a_i^2} - 1) / (e^s - 1)`` (from ``E[y | x_i] = e^{a_i x_i + (s - a_i^2)/2}``).
  Smooth but dense: every interaction carries some variance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uqmob.errors import UserInputError

__all__ = [
    "ExactStatistics",
    "exp_linear",
    "exp_linear_inputs",
    "exp_linear_statistics",
    "g_function",
    "g_function_inputs",
    "g_function_statistics",
    "ishigami",
    "ishigami_inputs",
    "ishigami_statistics",
]


@dataclass(frozen=True)
class ExactStatistics:
    """Exact moments and Sobol indices of a test function under its input distribution.

    Attributes
    ----------
    mean, variance
        Of the output.
    first, total
        ``(d,)`` first-order and total Sobol indices, in input order.

    Examples
    --------
    >>> s = ExactStatistics(1.0, 4.0, np.array([0.25, 0.75]), np.array([0.25, 0.75]))
    >>> s.std
    2.0
    """

    mean: float
    variance: float
    first: np.ndarray
    total: np.ndarray

    @property
    def std(self) -> float:
        """Standard deviation of the output."""
        return float(np.sqrt(self.variance))


def _coefficients(a: ArrayLike, name: str) -> np.ndarray:
    values = np.asarray(a, dtype=float)
    if values.ndim != 1 or values.size == 0 or not np.isfinite(values).all():
        raise UserInputError(
            f"{name}: the coefficients must be a non-empty 1-d array of finite numbers, got {a!r}"
        )
    return values


def _stacked(x: ArrayLike, dimension: int, name: str) -> np.ndarray:
    points = np.asarray(x, dtype=float)
    if points.ndim == 0 or points.shape[0] != dimension:
        raise UserInputError(
            f"{name}: x must have the {dimension} inputs on its first axis, got shape {points.shape}"
        )
    return points


# -- Ishigami ---------------------------------------------------------------------------------------
def ishigami_inputs() -> dict[str, dict[str, Any]]:
    """The classic input distribution: ``x1, x2, x3`` independent and uniform on ``[-pi, pi]``.

    Examples
    --------
    >>> ishigami_inputs()["x2"]["distribution"]
    'uniform'
    """
    return {name: {"distribution": "uniform", "lower": -np.pi, "upper": np.pi} for name in ("x1", "x2", "x3")}


def ishigami(x: ArrayLike, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """``sin x1 + a sin^2 x2 + b x3^4 sin x1`` of ``x`` with shape ``(3, ...)`` (radians).

    Examples
    --------
    >>> ishigami([[0.0, np.pi / 2], [0.0, np.pi / 2], [0.0, 1.0]]).tolist()
    [0.0, 8.1]
    """
    x1, x2, x3 = _stacked(x, 3, "ishigami")
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)


def ishigami_statistics(a: float = 7.0, b: float = 0.1) -> ExactStatistics:
    """Mean, variance and Sobol indices of :func:`ishigami` for ``x_i ~ U(-pi, pi)``.

    Examples
    --------
    >>> s = ishigami_statistics()
    >>> round(s.mean, 12), round(s.variance, 4)
    (3.5, 13.8446)
    >>> np.round(s.first, 4).tolist(), np.round(s.total, 4).tolist()
    ([0.3139, 0.4424, 0.0], [0.5576, 0.4424, 0.2437])
    """
    v1 = 0.5 * (1 + b * np.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * np.pi**8 * (1 / 18 - 1 / 50)
    variance = v1 + v2 + v13
    return ExactStatistics(
        mean=a / 2,
        variance=float(variance),
        first=np.array([v1, v2, 0.0]) / variance,
        total=np.array([v1 + v13, v2, v13]) / variance,
    )


# -- Sobol' g function ------------------------------------------------------------------------------
def g_function_inputs(dimension: int) -> dict[str, dict[str, Any]]:
    """``x0 .. x{d-1}`` independent and uniform on ``[0, 1]``.

    Examples
    --------
    >>> list(g_function_inputs(2))
    ['x0', 'x1']
    """
    return {f"x{i}": {"distribution": "uniform", "lower": 0.0, "upper": 1.0} for i in range(dimension)}


def g_function(x: ArrayLike, a: ArrayLike) -> np.ndarray:
    """``prod_i (|4 x_i - 2| + a_i) / (1 + a_i)`` of ``x`` with shape ``(len(a), ...)``.

    Examples
    --------
    >>> g_function([[0.0, 0.5], [1.0, 0.5]], a=[0.0, 1.0]).tolist()
    [3.0, 0.0]
    """
    coefficients = _coefficients(a, "g_function")
    if (coefficients <= -1).any():
        raise UserInputError(f"g_function: every a_i must be > -1, got {coefficients.tolist()}")
    points = _stacked(x, coefficients.size, "g_function")
    a_ = coefficients.reshape((-1,) + (1,) * (points.ndim - 1))
    return np.prod((np.abs(4 * points - 2) + a_) / (1 + a_), axis=0)


def g_function_statistics(a: ArrayLike) -> ExactStatistics:
    """Mean, variance and Sobol indices of :func:`g_function` for ``x_i ~ U(0, 1)``.

    Examples
    --------
    >>> s = g_function_statistics([0.0, 1.0, 9.0])
    >>> s.mean, round(s.variance, 6)
    (1.0, 0.449259)
    >>> np.round(s.first, 4).tolist(), np.round(s.total, 4).tolist()
    ([0.742, 0.1855, 0.0074], [0.8065, 0.2481, 0.0107])
    """
    coefficients = _coefficients(a, "g_function_statistics")
    partial = 1 / (3 * (1 + coefficients) ** 2)
    variance = float(np.prod(1 + partial) - 1)
    total = partial * np.prod(1 + partial) / (1 + partial)
    return ExactStatistics(mean=1.0, variance=variance, first=partial / variance, total=total / variance)


# -- exp(a . x) of standard normals -----------------------------------------------------------------
def exp_linear_inputs(dimension: int) -> dict[str, dict[str, Any]]:
    """``x0 .. x{d-1}`` independent standard normals.

    Examples
    --------
    >>> exp_linear_inputs(1)
    {'x0': {'distribution': 'normal', 'mean': 0.0, 'std': 1.0}}
    """
    return {f"x{i}": {"distribution": "normal", "mean": 0.0, "std": 1.0} for i in range(dimension)}


def exp_linear(x: ArrayLike, a: ArrayLike) -> np.ndarray:
    """``exp(sum_i a_i x_i)`` of ``x`` with shape ``(len(a), ...)``.

    Examples
    --------
    >>> exp_linear([[0.0, 1.0], [0.0, 2.0]], a=[0.5, 0.25]).tolist() == [1.0, float(np.e)]
    True
    """
    coefficients = _coefficients(a, "exp_linear")
    points = _stacked(x, coefficients.size, "exp_linear")
    return np.exp(np.tensordot(coefficients, points, axes=1))


def exp_linear_statistics(a: ArrayLike) -> ExactStatistics:
    """Mean, variance and Sobol indices of :func:`exp_linear` for ``x_i ~ N(0, 1)``.

    Examples
    --------
    >>> s = exp_linear_statistics([0.5, 0.5])
    >>> bool(np.isclose(s.mean, np.exp(0.25))), bool(np.isclose(s.variance, np.e**0.5 * (np.e**0.5 - 1)))
    (True, True)
    >>> np.round(s.first, 4).tolist(), np.round(s.total, 4).tolist()
    ([0.4378, 0.4378], [0.5622, 0.5622])
    """
    coefficients = _coefficients(a, "exp_linear_statistics")
    s2 = float(coefficients @ coefficients)
    variance = float(np.exp(s2) * np.expm1(s2))
    first = np.expm1(coefficients**2) / np.expm1(s2)
    total = 1 - np.expm1(s2 - coefficients**2) / np.expm1(s2)
    return ExactStatistics(mean=float(np.exp(s2 / 2)), variance=variance, first=first, total=total)
