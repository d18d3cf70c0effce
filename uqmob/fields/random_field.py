"""A study parameter that is a random field: its declaration, its KL modes as UQ parameters.

In a study a soil parameter may be declared as a field over the map::

    [parameters.cohesion]
    field = {mean = 8000.0, std = 1000.0, correlation_length_m = 5.0,
             kernel = "squared-exponential", variance_captured = 0.95}
    # or n_modes = 20 instead of variance_captured; distribution = "lognormal" for a positive field

:func:`parse_field` checks the table (every problem at once). :class:`RandomField` discretises it
on the map's grid by a KL expansion (:mod:`uqmob.fields.kl`) and exposes the ``m`` modes as
independent standard normal parameters ``cohesion_mode_1 ... cohesion_mode_m``
(:meth:`RandomField.mode_parameters`), which every design (MC, LHS, PCE, sparse PCE) handles
like any other parameter. A backend turns the modes' values back into the field's values at its
wheels with :meth:`RandomField.values`. :func:`field_groups` gathers the mode dimensions per
field for grouped Sobol indices (:func:`uqmob.pce.groups.group_total_indices`).

Normal field: ``f = mean + std g``. Lognormal field: ``f = exp(mu + s g)`` with
``s^2 = ln(1 + (std/mean)^2)`` and ``mu = ln(mean) - s^2/2`` (the lognormal parameter's map of
:mod:`uqmob.parameters`), so the untruncated field has the given mean and std at every point;
``g`` is the unit-variance KL field. Truncation lowers the variance by the share not captured.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uqmob.contract import is_real_number
from uqmob.errors import ParameterError, did_you_mean
from uqmob.fields.kernels import KERNELS, kernel_problem
from uqmob.fields.kl import KLExpansion, kl_expansion
from uqmob.parameters import UncertainParameter

FIELD_KEYS = (
    "mean",
    "std",
    "correlation_length_m",
    "kernel",
    "variance_captured",
    "n_modes",
    "distribution",
)
FIELD_DISTRIBUTIONS = ("normal", "lognormal")
_MODE_NAME = re.compile(r"^(?P<field>.+)_mode_(?P<k>[1-9][0-9]*)$")


def mode_name(field: str, k: int) -> str:
    """The UQ parameter name of mode ``k`` (1-based) of ``field``.

    Examples
    --------
    >>> mode_name("cohesion", 3)
    'cohesion_mode_3'
    """
    return f"{field}_mode_{k}"


@dataclass(frozen=True)
class FieldSpec:
    """A checked field declaration (see :func:`parse_field`)."""

    name: str
    mean: float
    std: float
    correlation_length_m: float
    kernel: str = "squared-exponential"
    variance_captured: float | None = 0.95
    n_modes: int | None = None
    distribution: str = "normal"


def _is_number(value: Any) -> bool:
    return is_real_number(value) and math.isfinite(value)


def field_problems(name: str, table: Mapping[str, Any]) -> list[str]:
    """Every problem of a ``field = {...}`` table, each naming the key, the value and what is allowed.

    Examples
    --------
    >>> for p in field_problems("cohesion", {"mean": 8000.0, "std": -1.0, "correlation_lenght_m": 5}):
    ...     print(p)
    [parameters.cohesion].field.correlation_lenght_m = 5: unknown key (did you mean 'correlation_length_m'?)
    [parameters.cohesion].field.std = -1.0: must be a number > 0
    [parameters.cohesion].field.correlation_length_m: missing (a number > 0 [m])
    """
    where = f"[parameters.{name}].field"
    problems = [
        f"{where}.{key} = {value!r}: unknown key{did_you_mean(str(key), FIELD_KEYS)}"
        for key, value in table.items()
        if key not in FIELD_KEYS
    ]
    for key in ("mean", "std", "correlation_length_m"):
        if key not in table:
            what = {"mean": "a number", "std": "a number > 0", "correlation_length_m": "a number > 0 [m]"}[
                key
            ]
            problems.append(f"{where}.{key}: missing ({what})")
            continue
        value = table[key]
        positive = key != "mean"
        if not _is_number(value) or (positive and not value > 0):
            problems.append(f"{where}.{key} = {value!r}: must be a number{' > 0' if positive else ''}")
    kernel = table.get("kernel", "squared-exponential")
    bad_kernel = kernel_problem(kernel)
    if bad_kernel:
        problems.append(f"{where}.{bad_kernel}")
    distribution = table.get("distribution", "normal")
    if distribution not in FIELD_DISTRIBUTIONS:
        problems.append(
            f"{where}.distribution = {distribution!r}: must be one of {', '.join(FIELD_DISTRIBUTIONS)}"
        )
    elif distribution == "lognormal" and _is_number(table.get("mean")) and not table["mean"] > 0:
        problems.append(f"{where}.mean = {table['mean']!r}: must be > 0 for a lognormal field")
    if "variance_captured" in table and "n_modes" in table:
        problems.append(f"{where}: give variance_captured or n_modes, not both")
    if "variance_captured" in table:
        v = table["variance_captured"]
        if not _is_number(v) or not 0.0 < v <= 1.0:
            problems.append(f"{where}.variance_captured = {v!r}: must be a number in (0, 1]")
    if "n_modes" in table:
        n = table["n_modes"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            problems.append(f"{where}.n_modes = {n!r}: must be a whole number >= 1")
    return problems


def parse_field(name: str, table: Mapping[str, Any]) -> FieldSpec:
    """Check a field table and convert it; raise :class:`~uqmob.errors.ParameterError` listing every problem.

    Examples
    --------
    >>> parse_field("cohesion", {"mean": 8000.0, "std": 1000.0, "correlation_length_m": 5.0, "n_modes": 20})
    ... # doctest: +NORMALIZE_WHITESPACE
    FieldSpec(name='cohesion', mean=8000.0, std=1000.0, correlation_length_m=5.0,
              kernel='squared-exponential', variance_captured=None, n_modes=20, distribution='normal')
    """
    problems = field_problems(name, table)
    if problems:
        raise ParameterError("; ".join(problems))
    n_modes = table.get("n_modes")
    return FieldSpec(
        name=name,
        mean=float(table["mean"]),
        std=float(table["std"]),
        correlation_length_m=float(table["correlation_length_m"]),
        kernel=str(table.get("kernel", "squared-exponential")),
        variance_captured=None if n_modes is not None else float(table.get("variance_captured", 0.95)),
        n_modes=None if n_modes is None else int(n_modes),
        distribution=str(table.get("distribution", "normal")),
    )


class RandomField:
    """A field parameter discretised on a map's grid: its KL modes and its values anywhere.

    Parameters
    ----------
    spec : FieldSpec
        The declaration.
    x, y : array_like
        The map's grid coordinates [m] (increasing).
    units : str
        The parameter's units (for the report).

    Examples
    --------
    >>> spec = parse_field("cohesion", {"mean": 8000.0, "std": 1000.0, "correlation_length_m": 100.0})
    >>> field = RandomField(spec, np.linspace(0.0, 40.0, 81), np.linspace(-10.0, 10.0, 41))
    >>> field.names  # a correlation length far beyond the map: one mode carries 95 %
    ('cohesion_mode_1',)
    >>> field.values(np.array([[1.0]]), [0.0, 40.0], [0.0, 0.0]).round(-1).tolist()
    [[8980.0, 8980.0]]
    """

    def __init__(self, spec: FieldSpec, x: npt.ArrayLike, y: npt.ArrayLike, units: str = "") -> None:
        self.spec = spec
        self.units = units
        self.expansion: KLExpansion = kl_expansion(
            spec.kernel,
            spec.correlation_length_m,
            x,
            y,
            variance_captured=spec.variance_captured,
            n_modes=spec.n_modes,
        )
        if spec.distribution == "lognormal":
            s2 = math.log1p((spec.std / spec.mean) ** 2)
            self._log = (math.log(spec.mean) - 0.5 * s2, math.sqrt(s2))

    @property
    def names(self) -> tuple[str, ...]:
        """The mode parameters' names, ``<field>_mode_1 ... _m``."""
        return tuple(mode_name(self.spec.name, k + 1) for k in range(self.expansion.n_modes))

    def mode_parameters(self) -> list[UncertainParameter]:
        """Independent standard normal parameters, one per mode, for the UQ layer's parameter space."""
        share = self.expansion.shares
        return [
            UncertainParameter(
                name,
                "normal",
                {"mean": 0.0, "std": 1.0},
                units="1",
                description=f"KL mode {k + 1} of the {self.spec.name} field ({share[k]:.1%} of its variance)",
            )
            for k, name in enumerate(self.names)
        ]

    def describe(self) -> str:
        """One line for the report: kernel, length, modes, variance captured, eigen-solver."""
        kl = self.expansion
        s = self.spec
        return (
            f"{s.name}: {s.distribution} field, mean {s.mean:g}, std {s.std:g} {self.units}, "
            f"{s.kernel} kernel, correlation length {s.correlation_length_m:g} m; "
            f"KL with {kl.n_modes} modes capturing {kl.variance_captured:.1%} of the variance "
            f"({kl.method} eigen-solver on a {kl.kl_grid_shape} grid)"
        )

    def _physical(self, g: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        if self.spec.distribution == "lognormal":
            mu, s = self._log
            return np.exp(mu + s * g)
        return self.spec.mean + self.spec.std * g

    def values(self, xi: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Field values for mode values ``xi`` ``(n_samples, m)`` at points shared by all samples."""
        return self._physical(self.expansion.realise(xi, x, y))

    def values_per_sample(
        self, xi: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike
    ) -> npt.NDArray[np.float64]:
        """Field values at each sample's own points, ``x``, ``y`` of shape ``(n_samples,) + S``."""
        return self._physical(self.expansion.realise_per_sample(xi, x, y))

    def grid_values(self, xi: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Field values on the map's grid, ``(n_samples, nx, ny)`` (for figures)."""
        return self._physical(self.expansion.grid_values(xi))


def field_groups(names: Sequence[str]) -> dict[str, list[int]]:
    """Dimensions of a parameter space grouped per field: every ``<f>_mode_<k>`` under ``f``.

    Other parameters form a group of their own. The groups feed
    :func:`uqmob.pce.groups.group_total_indices`.

    Examples
    --------
    >>> field_groups(["friction_angle", "cohesion_mode_1", "cohesion_mode_2"])
    {'friction_angle': [0], 'cohesion': [1, 2]}
    """
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        match = _MODE_NAME.match(name)
        groups.setdefault(match["field"] if match else name, []).append(i)
    return groups


__all__ = [
    "FIELD_KEYS",
    "KERNELS",
    "FieldSpec",
    "RandomField",
    "field_groups",
    "field_problems",
    "mode_name",
    "parse_field",
]
