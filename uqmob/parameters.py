"""Uncertain parameters: named, independent inputs and their map to standard variables.

Each :class:`UncertainParameter` is one physical input ``x`` written as a function of a
*standard* variable ``xi`` whose family has a classical orthogonal polynomial basis (Askey
scheme), generalising the paper's eqs. (1) and (7), ``G_i = mu_i + sigma_i xi_i``:

================== ======================================= ===================== ================
distribution       numbers                                 standard ``xi``       ``x(xi)``
================== ======================================= ===================== ================
normal             mean, std                               N(0, 1) (Hermite)     mean + std xi
uniform            lower, upper                            U(-1, 1) (Legendre)   mid + half xi
lognormal          mean, std (of ``x`` itself, not log x)  N(0, 1) (Hermite)     exp(m + s xi)
truncated-normal   mean, std (of the parent normal),       N(0, 1) truncated to  mean + std xi
                   lower, upper (one may be +-inf)         the standard bounds
beta               alpha, beta, lower, upper               Beta(a, b) on [-1, 1] affine
                                                           (Jacobi)
================== ======================================= ===================== ================

For the lognormal, ``s^2 = ln(1 + (std/mean)^2)`` and ``m = ln(mean) - s^2/2`` so that ``x`` has
exactly the given mean and standard deviation. Every map is monotone and invertible, so design
points can go back and forth between physical and standard space without loss.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import chaospy as cp
import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, is_real_number, is_snake_case
from uqmob.errors import ParameterError, UserInputError, did_you_mean, toml_key

#: Required numbers of each distribution, in the order they are printed.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "normal": ("mean", "std"),
    "uniform": ("lower", "upper"),
    "lognormal": ("mean", "std"),
    "truncated-normal": ("mean", "std", "lower", "upper"),
    "beta": ("alpha", "beta", "lower", "upper"),
}
#: Keys a parameter definition may carry besides its numbers.
OPTIONAL_KEYS = ("distribution", "units", "description")


def _number_problems(distribution: str, numbers: Mapping[str, float]) -> list[str]:
    """Constraints between the numbers of one distribution, as ``key = value: why`` lines."""
    problems = []
    if "std" in numbers and not numbers["std"] > 0:
        problems.append(f"std = {numbers['std']!r}: must be > 0")
    if "lower" in numbers and "upper" in numbers and not numbers["lower"] < numbers["upper"]:
        problems.append(f"lower = {numbers['lower']!r}: must be < upper = {numbers['upper']!r}")
    for key in ("alpha", "beta"):
        if key in numbers and not numbers[key] > 0:
            problems.append(f"{key} = {numbers[key]!r}: must be > 0")
    if distribution == "lognormal" and "mean" in numbers and not numbers["mean"] > 0:
        problems.append(f"mean = {numbers['mean']!r}: must be > 0 for a lognormal")
    if distribution == "truncated-normal" and not problems:
        lo, hi = numbers["lower"], numbers["upper"]
        if lo == -math.inf and hi == math.inf:
            return [
                f"lower = {lo!r}, upper = {hi!r}: a truncated normal needs one finite bound (else: normal)"
            ]
        mean, std = numbers["mean"], numbers["std"]
        # A window many std away from the mean has ~0 probability mass: the map would be singular.
        if (lo - mean) / std > 8 or (hi - mean) / std < -8:
            problems.append(f"[lower, upper] = [{lo!r}, {hi!r}] is more than 8 std from the mean")
    return problems


_BOUNDS = ("lower", "upper")

#: Other names of the distributions (other libraries', textbooks'), for a did-you-mean.
SYNONYMS: dict[str, str] = {
    "gaussian": "normal",
    "gauss": "normal",
    "norm": "normal",
    "log-normal": "lognormal",
    "lognorm": "lognormal",
    "log-gaussian": "lognormal",
    "truncnorm": "truncated-normal",
    "truncated-gaussian": "truncated-normal",
    "truncnormal": "truncated-normal",
    "flat": "uniform",
    "rectangular": "uniform",
    "unif": "uniform",
}


def distribution_hint(name: str) -> str:
    """``" (did you mean 'normal'?)"`` for a misspelt or synonymous distribution name, else ``""``.

    Examples
    --------
    >>> distribution_hint("gaussian"), distribution_hint("Truncated_Normal"), distribution_hint("unifrom")
    (" (did you mean 'normal'?)", " (did you mean 'truncated-normal'?)", " (did you mean 'uniform'?)")
    >>> distribution_hint("weibull")
    ''
    """
    key = str(name).strip().lower().replace("_", "-").replace(" ", "-")
    if key in DISTRIBUTIONS:
        return f" (did you mean {key!r}?)"
    if key in SYNONYMS:
        return f" (did you mean {SYNONYMS[key]!r}?)"
    close = difflib.get_close_matches(key, [*DISTRIBUTIONS, *SYNONYMS], n=1, cutoff=0.6)
    return f" (did you mean {SYNONYMS.get(close[0], close[0])!r}?)" if close else ""


def _may_be_infinite(distribution: str, key: str, value: float) -> bool:
    """A truncated normal may be truncated on one side only: ``lower = -inf`` or ``upper = inf``."""
    return distribution == "truncated-normal" and (
        (key == "lower" and value == -math.inf) or (key == "upper" and value == math.inf)
    )


def definition_problems(
    distribution: str, numbers: Mapping[str, Any], extra_keys: Sequence[str] = ()
) -> list[str]:
    """Every problem of one parameter definition, as ``key = value: why`` lines (empty if valid).

    Examples
    --------
    >>> for line in definition_problems("normal", {"mean": 1.0, "sdt": 2.0}):
    ...     print(line)
    sdt = 2.0: not a number of a normal (did you mean 'std'?); allowed: mean, std
    >>> definition_problems("normal", {"mean": 1.0})
    ["missing 'std' (a normal needs mean, std)"]
    """
    if distribution not in DISTRIBUTIONS:
        return [
            f"distribution = {distribution!r}: unknown{distribution_hint(distribution)}"
            f"; allowed: {', '.join(DISTRIBUTIONS)}"
        ]
    required = DISTRIBUTIONS[distribution]
    allowed = (*required, *extra_keys)
    unknown = {key: did_you_mean(key, allowed) for key in numbers if key not in required}
    # A missing key that a misspelt one stands for is said once, by the misspelling's line.
    meant = {hint.split("'")[1] for hint in unknown.values() if hint}
    problems = [
        f"missing {key!r} (a {distribution} needs {', '.join(required)})"
        for key in required
        if key not in numbers and key not in meant
    ]
    for key, value in numbers.items():
        if key in unknown:
            problems.append(
                f"{key} = {value!r}: not a number of a {distribution}{unknown[key]}"
                f"; allowed: {', '.join(allowed)}"
            )
        elif not is_real_number(value) or math.isnan(value):
            problems.append(f"{key} = {value!r}: must be a finite number")
        elif not math.isfinite(value) and not _may_be_infinite(distribution, key, float(value)):
            problems.append(
                f"{key} = {value!r}: must be a finite number"
                + (" (only a truncated normal's lower may be -inf, its upper inf)" if key in _BOUNDS else "")
            )
    if problems:
        return problems
    return _number_problems(distribution, numbers)


@dataclass(frozen=True)
class UncertainParameter:
    """One uncertain input: a name, a distribution and its numbers.

    Parameters
    ----------
    name
        snake_case name, as the backend knows the input.
    distribution
        One of :data:`DISTRIBUTIONS`.
    numbers
        The distribution's numbers, e.g. ``{"mean": 8000.0, "std": 1000.0}``.
    units
        Physical units, for the design's ``attrs["units"]``.

    Examples
    --------
    >>> p = UncertainParameter("cohesion", "normal", {"mean": 8000.0, "std": 1000.0}, units="Pa")
    >>> float(p.to_physical(np.array([-1.0, 0.0, 2.0]))[2])
    10000.0
    >>> p.describe()
    'cohesion ~ normal(mean=8000, std=1000) [Pa]'
    """

    name: str
    distribution: str
    numbers: Mapping[str, float]
    units: str = ""
    description: str = ""
    _standard: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        problems = definition_problems(self.distribution, self.numbers)
        if problems:
            raise ParameterError("; ".join(f"parameter {self.name!r}: {p}" for p in problems))
        object.__setattr__(self, "numbers", {k: float(v) for k, v in self.numbers.items()})
        object.__setattr__(self, "_standard", self._make_standard())

    def problems(self) -> list[str]:
        """Every problem of this definition (empty when it is valid)."""
        return definition_problems(self.distribution, self.numbers)

    # -- the standard variable and the maps --------------------------------------------------
    def _make_standard(self) -> Any:
        n = self.numbers
        if self.distribution in ("normal", "lognormal"):
            return cp.Normal(0.0, 1.0)
        if self.distribution == "uniform":
            return cp.Uniform(-1.0, 1.0)
        if self.distribution == "truncated-normal":
            lo, hi = (n["lower"] - n["mean"]) / n["std"], (n["upper"] - n["mean"]) / n["std"]
            return cp.TruncNormal(lo, hi, 0.0, 1.0)
        return cp.Beta(n["alpha"], n["beta"], -1.0, 1.0)

    @property
    def standard(self) -> Any:
        """The chaospy distribution of the standard variable ``xi``."""
        return self._standard

    @property
    def _lognormal_log_moments(self) -> tuple[float, float]:
        mean, std = self.numbers["mean"], self.numbers["std"]
        s2 = math.log1p((std / mean) ** 2)
        return math.log(mean) - s2 / 2, math.sqrt(s2)

    def _affine(self) -> tuple[float, float]:
        """``x = offset + scale * xi`` for every distribution but the lognormal."""
        n = self.numbers
        if self.distribution in ("normal", "truncated-normal"):
            return n["mean"], n["std"]
        return (n["lower"] + n["upper"]) / 2, (n["upper"] - n["lower"]) / 2

    def to_physical(self, xi: np.ndarray) -> np.ndarray:
        """Map standard values ``xi`` to physical values ``x``."""
        xi = np.asarray(xi, dtype=float)
        if self.distribution == "lognormal":
            m, s = self._lognormal_log_moments
            return np.exp(m + s * xi)
        offset, scale = self._affine()
        return offset + scale * xi

    def to_standard(self, x: np.ndarray) -> np.ndarray:
        """Map physical values ``x`` to standard values ``xi`` (inverse of :meth:`to_physical`)."""
        x = np.asarray(x, dtype=float)
        if self.distribution == "lognormal":
            m, s = self._lognormal_log_moments
            with np.errstate(divide="ignore", invalid="ignore"):
                return (np.log(x) - m) / s
        offset, scale = self._affine()
        return (x - offset) / scale

    @property
    def support(self) -> tuple[float, float]:
        """``(lower, upper)`` bounds of ``x``: closed for bounded inputs, open (0) for the lognormal."""
        n = self.numbers
        if self.distribution == "normal":
            return -math.inf, math.inf
        if self.distribution == "lognormal":
            return 0.0, math.inf
        return n["lower"], n["upper"]

    def outside_support(self, x: np.ndarray) -> np.ndarray:
        """True where ``x`` is not a possible value (NaN, out of bounds, <= 0 for a lognormal).

        Bounded inputs allow a relative 1e-12 of their width past each bound, the round-off of
        the map from the standard variable.
        """
        x = np.asarray(x, dtype=float)
        lower, upper = self.support
        if self.distribution == "lognormal":
            return ~(x > 0) | ~np.isfinite(x)
        slack = 1e-12 * (upper - lower) if math.isfinite(upper - lower) else 0.0
        return ~((x >= lower - slack) & (x <= upper + slack)) | np.isnan(x)

    def physical(self) -> Any:
        """The chaospy distribution of the physical variable (for checks and plots)."""
        n = self.numbers
        if self.distribution == "normal":
            return cp.Normal(n["mean"], n["std"])
        if self.distribution == "uniform":
            return cp.Uniform(n["lower"], n["upper"])
        if self.distribution == "lognormal":
            m, s = self._lognormal_log_moments
            return cp.LogNormal(m, s)
        if self.distribution == "truncated-normal":
            return cp.TruncNormal(n["lower"], n["upper"], n["mean"], n["std"])
        return cp.Beta(n["alpha"], n["beta"], n["lower"], n["upper"])

    def describe(self) -> str:
        """One line: ``name ~ distribution(numbers) [units]``."""
        numbers = ", ".join(f"{k}={self.numbers[k]:g}" for k in DISTRIBUTIONS[self.distribution])
        units = f" [{self.units}]" if self.units else ""
        return f"{self.name} ~ {self.distribution}({numbers}){units}"


class ParameterSpace:
    """An ordered set of independent uncertain parameters.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping(
    ...     {
    ...         "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0},
    ...         "friction_angle": {"distribution": "uniform", "lower": 25.0, "upper": 35.0},
    ...     }
    ... )
    >>> space.names, space.dimension
    (('cohesion', 'friction_angle'), 2)
    >>> space.to_physical(np.array([[1.0], [-1.0]])).ravel().tolist()
    [9000.0, 25.0]
    >>> ParameterSpace.from_mapping({"c": {"distribution": "normal", "mean": 1.0, "std": -1.0}}, "study.toml")
    Traceback (most recent call last):
    ...
    uqmob.errors.ParameterError: study.toml: parameter 'c': std = -1.0: must be > 0
    """

    def __init__(self, parameters: Sequence[UncertainParameter]) -> None:
        names = [p.name for p in parameters]
        if len(set(names)) != len(names):
            raise ParameterError(f"duplicate parameter names in {names}")
        if not names:
            raise ParameterError("a parameter space needs at least one uncertain parameter")
        self.parameters: tuple[UncertainParameter, ...] = tuple(parameters)

    @classmethod
    def from_mapping(
        cls, mapping: Mapping[str, Mapping[str, Any]], where: str = "", table: str | None = None
    ) -> ParameterSpace:
        """Build a space from ``{name: {"distribution": ..., <numbers>...}}``.

        Every problem of every parameter is collected into one :class:`~uqmob.errors.ParameterError`,
        one line each, prefixed with ``where`` (e.g. the study file). With ``table`` (the TOML table
        holding the definitions) each line names the key as it is written there,
        ``[parameters.cohesion].std``; without it, ``parameter 'cohesion': std``.

        Examples
        --------
        >>> ParameterSpace.from_mapping(
        ...     {"c": {"distribution": "normal", "mean": 1.0, "std": -1.0}}, "study.toml", table="parameters")
        Traceback (most recent call last):
        ...
        uqmob.errors.ParameterError: study.toml: [parameters.c].std = -1.0: must be > 0
        """
        prefix = f"{where}: " if where else ""
        problems: list[str] = []
        parameters = []
        if not isinstance(mapping, Mapping) or not mapping:
            raise ParameterError(f"{prefix}parameters must be a non-empty table of name -> definition")
        for name, definition in mapping.items():
            here = f"{prefix}[{table}.{toml_key(name)}]" if table else f"{prefix}parameter {name!r}"

            def at_key(problem: str, here: str = here) -> str:  # "[t.name].std = -1" / "[t.name]: missing"
                key = problem.split(" = ", 1)[0]
                return f"{here}.{problem}" if table and key.isidentifier() else f"{here}: {problem}"

            if not is_snake_case(name):
                problems.append(f"{here}: name must be snake_case")
                continue
            if not isinstance(definition, Mapping):
                problems.append(f"{here}: definition must be a table, got {definition!r}")
                continue
            if "distribution" not in definition:
                problems.append(f"{here}: missing 'distribution'; allowed: {', '.join(DISTRIBUTIONS)}")
                continue
            definition = dict(definition)
            distribution = definition.pop("distribution")
            units = definition.pop("units", "")
            description = definition.pop("description", "")
            numbers = definition
            texts = {"units": units, "description": description}
            not_text = [
                f"{key} = {value!r}: must be a string"
                for key, value in texts.items()
                if not isinstance(value, str)
            ]
            problems.extend(at_key(p) for p in not_text)  # and the definition is still checked
            if not isinstance(distribution, str):
                problems.append(at_key(f"distribution = {distribution!r}: must be a string"))
                continue
            found = definition_problems(distribution, numbers, OPTIONAL_KEYS[1:])
            if found:
                problems.extend(at_key(p) for p in found)
                continue
            parameters.append(UncertainParameter(name, distribution, numbers, str(units), str(description)))
        if problems:
            raise ParameterError("\n".join(problems))
        return cls(parameters)

    # -- views ---------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def dimension(self) -> int:
        return len(self.parameters)

    def __getitem__(self, name: str) -> UncertainParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def __len__(self) -> int:
        return self.dimension

    def __repr__(self) -> str:
        return f"ParameterSpace({', '.join(self.names)})"

    def describe(self) -> str:
        """One line per parameter."""
        return "\n".join(p.describe() for p in self.parameters)

    @property
    def standard_joint(self) -> Any:
        """chaospy joint distribution of the independent standard variables ``xi``."""
        return cp.J(*(p.standard for p in self.parameters))

    @property
    def chaospy_joint(self) -> Any:
        """chaospy joint distribution of the physical variables."""
        return cp.J(*(p.physical() for p in self.parameters))

    # -- maps ----------------------------------------------------------------------------------
    def to_physical(self, xi: np.ndarray) -> np.ndarray:
        """Map standard points, shape ``(dimension, n)``, to physical points of the same shape."""
        return self._map(xi, lambda p, row: p.to_physical(row))

    def to_standard(self, x: np.ndarray | xr.Dataset) -> np.ndarray:
        """Map physical points (``(dimension, n)`` array or a design Dataset) to standard points."""
        if isinstance(x, xr.Dataset):
            x = np.stack([np.asarray(x[name].values, dtype=float) for name in self.names])
        return self._map(x, lambda p, row: p.to_standard(row))

    def check_support(self, points: xr.Dataset, what: str = "points") -> None:
        """Raise a :class:`~uqmob.errors.UserInputError` if a point lies outside an input's support.

        A PCE is fitted on the inputs' distributions: beyond a uniform's bounds it extrapolates
        a polynomial, and a lognormal has no standard value at ``x <= 0``.

        Examples
        --------
        >>> space = ParameterSpace.from_mapping({"k": {"distribution": "lognormal", "mean": 1, "std": 0.2}})
        >>> space.check_support(xr.Dataset({"k": ("sample", [0.5, -1.0])}))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        uqmob.errors.UserInputError: points: parameter 'k' = -1.0 (sample 1) is outside its support: x > 0 ...
        """
        problems = []
        for p in self.parameters:
            values = np.asarray(points[p.name].values, dtype=float).ravel()
            bad = np.flatnonzero(p.outside_support(values))
            labels = np.arange(values.size)
            if points[p.name].dims == (SAMPLE,) and SAMPLE in points.coords:
                labels = points[SAMPLE].values
            if bad.size:
                lower, upper = p.support
                allowed = "x > 0" if p.distribution == "lognormal" else f"{lower:g} <= x <= {upper:g}"
                more = f" and {bad.size - 1} more" if bad.size > 1 else ""
                where = f"sample {labels[bad[0]]}{more}"
                problems.append(
                    f"{what}: parameter {p.name!r} = {float(values[bad[0]])!r} ({where}) is outside its "
                    f"support: {allowed} ({p.distribution})"
                )
        if problems:
            raise UserInputError("\n".join(problems))

    def from_unit_cube(self, u: np.ndarray) -> np.ndarray:
        """Map points of the unit cube, ``(dimension, n)``, to standard points by the inverse CDF."""
        u = np.asarray(u, dtype=float)
        return np.stack(
            [np.asarray(p.standard.inv(row), dtype=float) for p, row in zip(self.parameters, u, strict=True)]
        )

    def _map(
        self, points: np.ndarray, fn: Callable[[UncertainParameter, np.ndarray], np.ndarray]
    ) -> np.ndarray:
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[0] != self.dimension:
            raise ValueError(f"points must have shape ({self.dimension}, n), got {points.shape}")
        return np.stack([fn(p, row) for p, row in zip(self.parameters, points, strict=True)])

    def to_dataset(self, xi: np.ndarray) -> xr.Dataset:
        """Standard points ``(dimension, n)`` as a design Dataset in physical units."""
        x = self.to_physical(xi)
        n = x.shape[1]
        return xr.Dataset(
            {
                p.name: (SAMPLE, row, {"units": p.units, "long_name": p.description or p.name})
                for p, row in zip(self.parameters, x, strict=True)
            },
            coords={SAMPLE: np.arange(n)},
        )
