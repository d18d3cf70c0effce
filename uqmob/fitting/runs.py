"""Reading existing runs: a CSV of scalar outputs or a netCDF file with ``time``, checked.

A **CSV** has one row per run and one column per parameter and output. A header may carry units
in brackets, ``cohesion [Pa]``; a column ``status`` (``ok`` or a reason the run failed) is optional.
A **netCDF** file holds variables along ``sample`` (outputs may have ``time``, ``wheel``), units
in ``attrs["units"]``; a uqmob method file (``DIR/<method>.nc`` of ``uqmob run``, groups
``design`` and ``runs``) is read as its design and runs.

Checked, all problems at once in one :class:`~uqmob.errors.UserInputError`: every parameter of the
study has a column; a column's units, where given, are the parameter's (an output's: those the
backend declares in its ``output_template``, where it has one); parameters and outputs
are numbers without NaN (a failed run says so in ``status``); the inputs lie in the support of
their distributions; ``[analysis].outputs`` are present.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from uqmob.contract import OK, SAMPLE, STATUS
from uqmob.errors import UserInputError
from uqmob.parameters import ParameterSpace
from uqmob.study.analysis_outputs import BOOKKEEPING

_HEADER = re.compile(r"^\s*([^\[\]]+?)\s*(?:\[([^\[\]]*)\])?\s*$")
#: Columns that are neither parameters nor outputs (the run cache's keys and timings too).
BOOKKEEPING_COLUMNS = (STATUS, SAMPLE, *BOOKKEEPING)


def _read_csv(path: Path) -> xr.Dataset:
    try:
        frame = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise UserInputError(f"--runs {path}: cannot read it as CSV: {exc}") from exc
    variables: dict[str, Any] = {}
    problems = []
    for column in frame.columns:
        match = _HEADER.match(str(column))
        if match is None:
            problems.append(f"--runs {path}: column header {column!r}: write NAME or NAME [UNITS]")
            continue
        name, units = match.group(1), match.group(2)
        values = frame[column].to_numpy()
        attrs = {} if units is None else {"units": units.strip()}
        variables[name] = xr.Variable(SAMPLE, values, attrs)
    if problems:
        raise UserInputError("\n".join(problems))
    sample = np.arange(len(frame))
    if SAMPLE in variables:
        sample = np.asarray(variables.pop(SAMPLE).values)
    return xr.Dataset(variables, coords={SAMPLE: sample})


def _read_netcdf(path: Path) -> xr.Dataset:
    from uqmob.store import ENGINE

    try:
        with xr.open_datatree(path, engine=ENGINE, decode_times=False, decode_timedelta=False) as tree:
            tree = tree.load()
    except (OSError, ValueError) as exc:
        raise UserInputError(f"--runs {path}: cannot read it as netCDF: {exc}") from exc
    if "design" in tree.children and "runs" in tree.children:  # a uqmob method file
        design, runs = tree["design"].to_dataset(), tree["runs"].to_dataset()
        return xr.merge([design, runs], compat="override", join="left")
    return tree.to_dataset()


def read_runs(
    path: str | Path,
    space: ParameterSpace,
    outputs: tuple[str, ...] | None = None,
    output_units: Mapping[str, str] | None = None,
) -> tuple[xr.Dataset, xr.Dataset]:
    """The design (parameters along ``sample``) and the runs (outputs and ``status``) in ``path``.

    Parameters
    ----------
    path
        A ``.csv`` or ``.nc`` file.
    space
        The study's parameters: the names, units and supports the file must match.
    outputs
        The outputs the study reports (``[analysis].outputs``); ``None``: every other numeric column.
    output_units
        The units the backend declares for its outputs (:func:`declared_output_units`); an output
        column whose units are given (CSV ``name [units]``, netCDF ``attrs["units"]``) must have
        these. ``None``: the backend declares none, nothing to check.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> space = ParameterSpace.from_mapping({"k": {"distribution": "uniform", "lower": 0, "upper": 2,
    ...                                           "units": "m"}})
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "runs.csv"
    >>> _ = path.write_text("k [cm],y [N]\\n1.0,2.0\\n0.5,nan\\n")
    >>> read_runs(path, space)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: --runs ...runs.csv: column 'k' is in cm; the study's parameter k is in m
    --runs ...runs.csv: output 'y' is NaN in 1 run (sample 1); mark a failed run in a 'status' column
    """
    path = Path(path)
    if not path.is_file():
        raise UserInputError(f"--runs {path}: no such file (give a .csv or .nc file of runs)")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        data = _read_csv(path)
    elif suffix in (".nc", ".nc4", ".netcdf", ".h5"):
        data = _read_netcdf(path)
    else:
        raise UserInputError(f"--runs {path}: unknown file type {suffix!r}; allowed: .csv, .nc")
    where = f"--runs {path}"
    problems: list[str] = []
    if SAMPLE not in data.dims:
        raise UserInputError(f"{where}: no {SAMPLE!r} dim (variables along 'sample', one per run)")
    present = [str(v) for v in data.data_vars]
    missing = [name for name in space.names if name not in data]
    if missing:
        problems.append(
            f"{where}: no column for parameter{'s' if len(missing) > 1 else ''} "
            f"{', '.join(map(repr, missing))} (the study's parameters: {', '.join(space.names)}; "
            f"the file has: {', '.join(present)})"
        )
    status = _status(data)
    ok = status == OK
    for p in space.parameters:
        if p.name not in data:
            continue
        var = data[p.name]
        units = var.attrs.get("units")
        if units is not None and str(units) != p.units:
            problems.append(
                f"{where}: column {p.name!r} is in {units or 'no units'}; the study's parameter "
                f"{p.name} is in {p.units or 'no units'}"
            )
        problems += _number_problems(where, f"parameter {p.name!r}", var, np.ones_like(ok))
    names = [n for n in present if n not in space.names and n not in BOOKKEEPING_COLUMNS]
    if outputs is not None:
        absent = [n for n in outputs if n not in data]
        if absent:
            problems.append(
                f"{where}: no output {', '.join(map(repr, absent))} ([analysis].outputs); "
                f"the file has: {', '.join(present)}"
            )
        names = [n for n in outputs if n in data]
    names = [n for n in names if np.issubdtype(data[n].dtype, np.number) or outputs is not None]
    if not names and outputs is None:
        problems.append(f"{where}: no output column besides the parameters {', '.join(space.names)}")
    for name in names:
        problems += _number_problems(where, f"output {name!r}", data[name], ok)
        given = data[name].attrs.get("units")
        expected = None if output_units is None else output_units.get(name)
        if given is not None and expected is not None and str(given) != expected:
            problems.append(
                f"{where}: output column {name!r} is in {given or 'no units'}; the backend's output "
                f"{name} is in {expected or 'no units'}"
            )
    if problems:
        raise UserInputError("\n".join(problems))
    design = xr.Dataset(
        {
            p.name: (
                SAMPLE,
                np.asarray(data[p.name].values, dtype=float),
                {"units": p.units, "long_name": p.description or p.name},
            )
            for p in space.parameters
        },
        coords={SAMPLE: data[SAMPLE].values},
    )
    space.check_support(design, where)
    runs = data[names].drop_vars([c for c in data[names].coords if c != SAMPLE and SAMPLE in data[c].dims])
    runs[STATUS] = (SAMPLE, status.astype(object))
    return design, runs


def declared_output_units(backend: object, scenario: Mapping[str, Any]) -> dict[str, str] | None:
    """Output name -> units from the backend's optional ``output_template(scenario)``; else ``None``.

    Examples
    --------
    >>> class Declares:
    ...     def output_template(self, scenario):
    ...         return xr.Dataset({"y": ("sample", np.empty(0), {"units": "m"}), "status": ("sample", [])})
    >>> declared_output_units(Declares(), {}), declared_output_units(object(), {})
    ({'y': 'm'}, None)
    """
    template = getattr(backend, "output_template", None)
    if not callable(template):
        return None
    declared = template(dict(scenario))
    return {str(n): str(v.attrs.get("units", "")) for n, v in declared.data_vars.items() if n != STATUS}


def _status(data: xr.Dataset) -> np.ndarray:
    if STATUS not in data:
        return np.full(data.sizes[SAMPLE], OK, dtype=object)
    values = data[STATUS].values
    return np.array([OK if str(v).strip() == OK else str(v) for v in values], dtype=object)


def _number_problems(where: str, what: str, var: xr.DataArray, ok: np.ndarray) -> list[str]:
    """A column that is not numeric, or NaN / infinite in a run marked ok."""
    if not (np.issubdtype(var.dtype, np.number) or var.dtype == bool):
        return [f"{where}: {what} holds non-numbers (e.g. {var.values.ravel()[0]!r})"]
    values = np.asarray(var.transpose(SAMPLE, ...).values, dtype=float).reshape(var.sizes[SAMPLE], -1)
    bad = ~np.isfinite(values).all(axis=1) & np.asarray(ok, dtype=bool)
    if not bad.any():
        return []
    samples = np.asarray(var[SAMPLE].values)[bad] if SAMPLE in var.coords else np.flatnonzero(bad)
    shown = ", ".join(str(s) for s in samples[:5]) + (" ..." if bad.sum() > 5 else "")
    n = int(bad.sum())
    return [
        f"{where}: {what} is NaN in {n} run{'s' if n > 1 else ''} (sample{'s' if n > 1 else ''} {shown}); "
        "mark a failed run in a 'status' column"
    ]


__all__ = ["BOOKKEEPING_COLUMNS", "declared_output_units", "read_runs"]
