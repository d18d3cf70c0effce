"""Random-field parameters in a study: ``[parameters.NAME]`` holding ``field = {...}``.

The loader hands each such table to :func:`uqmob.fields.parse_field` (its problems are collected
with every other), asks the backend for the grid its fields live on, with the optional method
``field_grid(scenario) -> (x, y)`` (increasing axes in metres: the rover backends' heightmap or
soil-map grid), and builds :class:`uqmob.fields.RandomField` on it. In the parameter space NAME is
replaced, in place, by the field's KL modes ``NAME_mode_1 .. NAME_mode_m`` (independent standard
normals, :meth:`~uqmob.fields.RandomField.mode_parameters`); NAME itself is not an input of the
runs. The backend gets the declarations in the scenario under the reserved key ``fields``::

    scenario["fields"] = {NAME: {**field_table_as_written, "n_modes": m}}

(a ``variance_captured`` written is left out there: :func:`~uqmob.fields.parse_field` takes one of
the two) and rebuilds ``RandomField(parse_field(NAME, table), x, y)`` on its own grid: with
``n_modes`` fixed to ``m`` its expansion is the loader's exactly. A backend without ``field_grid`` gets one
problem, ``parameter NAME: backend B has no map for a random field (field = {...})``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uqmob.errors import UserInputError, did_you_mean, toml_key
from uqmob.study.problems import short_repr

#: The scenario key under which the backend receives the field declarations.
FIELDS_KEY = "fields"
#: Keys a field parameter's table may hold besides ``field``.
FIELD_PARAMETER_KEYS = ("field", "units", "description")


@dataclass
class FieldDeclarations:
    """The field parameters of one study, filled in as the loader checks them."""

    #: NAME -> the ``[parameters.NAME]`` table (``field`` and optionally ``units``, ``description``).
    tables: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: NAME -> the mode parameters' definitions, in mode order (once the field is built).
    modes: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    #: NAME -> what the backend receives in ``scenario["fields"]``.
    scenario: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: NAME -> the description for the report and summary.json.
    described: dict[str, dict[str, Any]] = field(default_factory=dict)


def split_fields(
    parameters: Mapping[str, Mapping[str, Any]], source: str
) -> tuple[FieldDeclarations, list[str]]:
    """The field parameters of ``[parameters]`` and the problems of their tables (all at once).

    Examples
    --------
    >>> decl, problems = split_fields(
    ...     {"c": {"field": {"mean": 1.0, "std": -1.0, "correlation_length_m": 2.0}, "mean": 3.0},
    ...      "d": {"distribution": "normal", "mean": 0.0, "std": 1.0}}, "s.toml")
    >>> list(decl.tables)
    ['c']
    >>> for p in problems:
    ...     print(p)
    ... # doctest: +NORMALIZE_WHITESPACE
    s.toml: [parameters.c].mean = 3.0: not a key of a field parameter (the field's numbers go inside
    field = {...}); allowed: field, units, description
    s.toml: [parameters.c].field.std = -1.0: must be a number > 0
    """
    from uqmob.fields.random_field import field_problems

    declarations = FieldDeclarations()
    problems: list[str] = []
    for name, table in parameters.items():
        if not isinstance(table, Mapping) or "field" not in table:
            continue
        declarations.tables[name] = dict(table)
        here = f"{source}: [parameters.{toml_key(name)}]"
        for key, value in table.items():
            if key not in FIELD_PARAMETER_KEYS:
                problems.append(
                    f"{here}.{key} = {short_repr(value)}: not a key of a field parameter (the field's "
                    f"numbers go inside field = {{...}}){did_you_mean(str(key), FIELD_PARAMETER_KEYS)}; "
                    f"allowed: {', '.join(FIELD_PARAMETER_KEYS)}"
                )
        spec = table["field"]
        if not isinstance(spec, Mapping):
            problems.append(
                f"{here}.field = {short_repr(spec)}: must be a table {{mean = ..., std = ..., ...}}"
            )
            continue
        problems.extend(f"{source}: {p}" for p in field_problems(name, spec))
    return declarations, problems


def build_fields(
    declarations: FieldDeclarations,
    backend: Any,
    backend_name: str,
    scenario: Mapping[str, Any],
    units: Mapping[str, str],
    source: str,
    problems: list[str] | None,
    *,
    grid: bool = True,
) -> None:
    """Build every valid field on ``backend``'s grid and fill ``declarations`` (problems appended).

    Only the names in ``units`` (the backend's parameters) are built. ``grid=False`` (the scenario
    has problems of its own) only checks that the backend can take fields at all. ``problems``
    None: a best effort for a stored study (nothing is reported, a field that cannot be built is
    left unbuilt).
    """
    from uqmob.fields.random_field import RandomField, parse_field

    report = problems if problems is not None else []
    grid_of = getattr(backend, "field_grid", None)
    if declarations.tables and FIELDS_KEY not in _scenario_keys(backend) and callable(grid_of):
        report.append(
            f"{source}: [parameters.{toml_key(next(iter(declarations.tables)))}].field: backend "
            f"{backend_name!r} has field_grid but no scenario key {FIELDS_KEY!r}: it cannot receive "
            "the fields"
        )
        return
    axes: tuple[np.ndarray, np.ndarray] | None = None
    for name, table in declarations.tables.items():
        if name not in units:
            continue  # not a parameter of the backend: said already
        here = f"{source}: [parameters.{toml_key(name)}].field"
        if not callable(grid_of):
            report.append(
                f"{here}: parameter {name}: backend {backend_name!r} has no map for a random field "
                f"(field = {short_repr(table['field'], 120)})"
            )
            continue
        if not grid:
            continue
        try:
            spec = parse_field(name, table["field"])
        except (UserInputError, TypeError):  # its problems are split_fields' to report
            continue
        if axes is None:
            try:
                x, y = grid_of(dict(scenario))
                axes = (np.asarray(x, dtype=float), np.asarray(y, dtype=float))
            except (UserInputError, ValueError, TypeError, KeyError, OSError) as exc:  # e.g. a map file
                report.append(f"{here}: backend {backend_name!r} gives no grid for the field: {exc}")
                return
        try:
            random_field = RandomField(spec, axes[0], axes[1], units.get(name, ""))
        except (UserInputError, ValueError) as exc:
            report.append(f"{here}: cannot expand the field on the backend's grid: {exc}")
            continue
        add_field(declarations, name, random_field)


def add_field(declarations: FieldDeclarations, name: str, random_field: Any) -> None:
    """Record a built :class:`~uqmob.fields.RandomField` under ``name``."""
    table = declarations.tables[name]
    kl = random_field.expansion
    declarations.modes[name] = {
        p.name: {
            "distribution": "normal",
            "mean": 0.0,
            "std": 1.0,
            "units": p.units,
            "description": p.description,
        }
        for p in random_field.mode_parameters()
    }
    written = {k: v for k, v in dict(table["field"]).items() if k != "variance_captured"}
    declarations.scenario[name] = {**written, "n_modes": int(kl.n_modes)}
    spec = random_field.spec
    declarations.described[name] = {
        "n_modes": int(kl.n_modes),
        "variance_captured": float(kl.variance_captured),
        "kernel": spec.kernel,
        "correlation_length_m": float(spec.correlation_length_m),
        "eigen_solver": str(kl.method),
        "distribution": spec.distribution,
        "mean": float(spec.mean),
        "std": float(spec.std),
        "units": random_field.units,
        "kl_grid_shape": None if kl.kl_grid_shape is None else [int(v) for v in kl.kl_grid_shape],
        "describe": random_field.describe(),
    }


def expand_modes(
    parameters: Mapping[str, Mapping[str, Any]], declarations: FieldDeclarations
) -> dict[str, dict[str, Any]]:
    """``parameters`` with every built field's NAME replaced, in place, by its mode parameters.

    A field not built (a problem was reported, or a stored study without its backend) keeps a
    standard normal stand-in under its own name, so the methods can still be checked.
    """
    out: dict[str, dict[str, Any]] = {}
    for name, definition in parameters.items():
        if name not in declarations.tables:
            out[name] = dict(definition)
        elif name in declarations.modes:
            out.update(declarations.modes[name])
        else:
            out[name] = {"distribution": "normal", "mean": 0.0, "std": 1.0}
    return out


def _scenario_keys(backend: Any) -> Mapping[str, Any]:
    keys = getattr(backend, "scenario_keys", None)
    try:
        return dict(keys()) if callable(keys) else {}
    except Exception:  # a backend whose keys need more than we have: not ours to judge here
        return {}


__all__ = ["FIELDS_KEY", "FieldDeclarations", "add_field", "build_fields", "expand_modes", "split_fields"]
