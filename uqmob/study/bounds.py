"""Distributions inside the valid range: the mass a study's input puts where the backend cannot run.

A backend may declare each parameter's valid range (:class:`uqmob.backend.ParameterInfo`'s
``lower``/``upper``). A normal cohesion of 80 +- 60 Pa puts 9.1 % of its probability below 0: a
tenth of the runs would fail, and what the others give is a conditional answer nobody asked for.
:func:`bounds_problems` measures that mass and, above :data:`MAX_MASS_OUTSIDE`, makes it an error
that suggests a distribution of the same mean and standard deviation inside the range (a
truncated normal, or a lognormal for a quantity bounded below by 0); a smaller mass is a warning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import optimize, stats

from uqmob.backend import ParameterInfo
from uqmob.errors import UserInputError, toml_key
from uqmob.parameters import UncertainParameter

#: Largest probability a distribution may put outside a parameter's valid range; above it,
#: ``uqmob validate`` fails (exit 2), at or below it, it warns.
MAX_MASS_OUTSIDE = 1e-3
#: Smaller masses are not worth a warning (a normal 10 std from a bound: 8e-24).
NEGLIGIBLE_MASS = 1e-9


def mass_outside(parameter: UncertainParameter, info: ParameterInfo) -> tuple[float, float]:
    """Probability that ``parameter`` falls below ``info.lower`` and above ``info.upper``.

    Examples
    --------
    >>> p = UncertainParameter("cohesion", "normal", {"mean": 80.0, "std": 60.0})
    >>> below, above = mass_outside(p, ParameterInfo("cohesion", "Pa", 80.0, "c", lower=0.0))
    >>> round(100 * below, 1), above
    (9.1, 0.0)
    """
    dist = parameter.physical()
    below = above = 0.0
    if info.lower is not None and math.isfinite(info.lower):
        below = float(dist.cdf(float(info.lower)))
    if info.upper is not None and math.isfinite(info.upper):
        above = 1.0 - float(dist.cdf(float(info.upper)))
    return max(below, 0.0), max(above, 0.0)


def matching_truncated_normal(
    mean: float, std: float, lower: float, upper: float
) -> tuple[float, float] | None:
    """The parent ``(mean, std)`` of a normal truncated to ``[lower, upper]`` whose own mean and
    standard deviation are ``mean`` and ``std``; None when no truncated normal has them.

    Examples
    --------
    >>> parent = matching_truncated_normal(80.0, 60.0, 0.0, math.inf)
    >>> t = stats.truncnorm(-parent[0] / parent[1], math.inf, loc=parent[0], scale=parent[1])
    >>> round(float(t.mean()), 6), round(float(t.std()), 6)
    (80.0, 60.0)
    >>> matching_truncated_normal(10.0, 20.0, 0.0, math.inf) is None  # an exponential's spread is the most
    True
    """
    if not (lower < mean < upper) or not std > 0:
        return None

    def residual(z: np.ndarray) -> np.ndarray:
        mu, sigma = z[0] * std + mean, math.exp(z[1]) * std
        t = stats.truncnorm((lower - mu) / sigma, (upper - mu) / sigma, loc=mu, scale=sigma)
        return np.array([(t.mean() - mean) / std, (t.std() - std) / std])

    solution = optimize.least_squares(residual, np.zeros(2), xtol=1e-12, ftol=1e-12, gtol=1e-12)
    if not solution.success or np.max(np.abs(residual(solution.x))) > 1e-6:
        return None
    mu, sigma = solution.x[0] * std + mean, math.exp(solution.x[1]) * std
    # a parent far outside its window has ~no mass there: the map to the standard variable breaks
    if (lower - mu) / sigma > 8 or (upper - mu) / sigma < -8:
        return None
    return float(mu), float(sigma)


def _number(x: float) -> str:
    return "inf" if x == math.inf else "-inf" if x == -math.inf else f"{x:.6g}"


def suggestions(parameter: UncertainParameter, info: ParameterInfo) -> list[str]:
    """Definitions of the same mean and std inside ``info``'s range, as TOML one-liners.

    Examples
    --------
    >>> p = UncertainParameter("cohesion", "normal", {"mean": 80.0, "std": 60.0})
    >>> for line in suggestions(p, ParameterInfo("cohesion", "Pa", 80.0, "c", lower=0.0)):
    ...     print(line)
    distribution = "truncated-normal", mean = 4.56231, std = 98.1581, lower = 0, upper = inf
    distribution = "lognormal", mean = 80, std = 60
    """
    dist = parameter.physical()
    mean, std = float(dist.mom(1)), math.sqrt(max(float(dist.mom(2)) - float(dist.mom(1)) ** 2, 0.0))
    lower = float(info.lower) if info.lower is not None else -math.inf
    upper = float(info.upper) if info.upper is not None else math.inf
    found = []
    parent = matching_truncated_normal(mean, std, lower, upper)
    if parent is not None:
        found.append(
            f'distribution = "truncated-normal", mean = {_number(parent[0])}, std = {_number(parent[1])}, '
            f"lower = {_number(lower)}, upper = {_number(upper)}"
        )
    if lower == 0.0 and upper == math.inf and mean > 0:
        found.append(f'distribution = "lognormal", mean = {_number(mean)}, std = {_number(std)}')
    return found


def bounds_problems(
    source: str, backend: str, definition: Mapping[str, Any], info: ParameterInfo
) -> tuple[list[str], list[str]]:
    """``(errors, warnings)`` about the mass a parameter's distribution puts outside its valid range.

    ``definition`` is the study's ``[parameters.NAME]`` table; one that is not valid is skipped
    (its own problems are reported elsewhere).

    Examples
    --------
    >>> info = ParameterInfo("cohesion", "Pa", 80.0, "c", lower=0.0)
    >>> errors, warnings = bounds_problems(
    ...     "s.toml", "numpy-rover", {"distribution": "normal", "mean": 80.0, "std": 60.0}, info)
    >>> print(errors[0])  # doctest: +NORMALIZE_WHITESPACE
    s.toml: [parameters.cohesion]: normal(mean=80, std=60) puts 9.1 % of its probability below 0,
    outside the valid range [0, inf) of numpy-rover's cohesion (at most 0.1 % allowed: those runs
    would fail and the rest describe a different distribution); with the same mean and std inside
    the range: distribution = "truncated-normal", mean = 4.56231, std = 98.1581, lower = 0,
    upper = inf; or distribution = "lognormal", mean = 80, std = 60
    >>> errors, warnings = bounds_problems(
    ...     "s.toml", "numpy-rover", {"distribution": "normal", "mean": 80.0, "std": 25.0}, info)
    >>> errors, warnings[0].split(", outside")[0]
    ([], 's.toml: [parameters.cohesion]: normal(mean=80, std=25) puts 0.069 % of its probability below 0')
    """
    if not info.bounded:
        return [], []
    numbers = {k: v for k, v in definition.items() if k not in ("distribution", "units", "description")}
    try:
        parameter = UncertainParameter(info.name, str(definition.get("distribution")), numbers)
    except (UserInputError, TypeError, ValueError):
        return [], []
    below, above = mass_outside(parameter, info)
    total = below + above
    if total <= NEGLIGIBLE_MASS:
        return [], []
    sides = []
    if below > NEGLIGIBLE_MASS:
        sides.append(f"below {_number(float(info.lower))}")  # type: ignore[arg-type]
    if above > NEGLIGIBLE_MASS:
        sides.append(f"above {_number(float(info.upper))}")  # type: ignore[arg-type]
    described = parameter.describe().split(" ~ ", 1)[1]
    head = (
        f"{source}: [parameters.{toml_key(info.name)}]: {described} puts {_percent(total)} of its "
        f"probability {' and '.join(sides)}, outside the valid range {info.range_text()} of "
        f"{backend}'s {info.name}"
    )
    if total <= MAX_MASS_OUTSIDE:
        return [], [f"{head}; about {_percent(total)} of the runs may fail"]
    options = suggestions(parameter, info)
    hint = "; with the same mean and std inside the range: " + "; or ".join(options) if options else ""
    return [
        f"{head} (at most {_percent(MAX_MASS_OUTSIDE)} allowed: those runs would fail and the rest "
        f"describe a different distribution){hint}"
    ], []


def _percent(p: float) -> str:
    """``9.1 %``, ``0.13 %``: two significant digits.

    Examples
    --------
    >>> _percent(0.0912), _percent(0.00131), _percent(1e-3)
    ('9.1 %', '0.13 %', '0.1 %')
    """
    return f"{100 * p:.2g} %"
