"""The data contract between layers: names of dims and variables, and its validators.

Every layer of uqmob passes :class:`xarray.Dataset` objects with named dims (``sample``,
``time``, ``wheel``, ...), snake_case variable names and units in ``attrs["units"]``. A
backend's output may carry a per-sample ``status`` variable: ``"ok"`` or the reason a run
failed.

Statistics datasets stored by the UQ layer (``Result.to_dataset()``) name their variables
``<output>__<statistic>`` (``x__mean``, ``slip_ratio__sobol_first``): a double underscore joins two
snake_case names, so an output's statistics never collide with another output's name.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Iterable
from typing import TypeGuard

import numpy as np
import xarray as xr

SAMPLE = "sample"
TIME = "time"
WHEEL = "wheel"
TERM = "term"
STATUS = "status"
OK = "ok"

_SNAKE = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)*$")


def is_snake_case(name: object) -> bool:
    """True for names like ``slip_ratio`` or ``x``.

    Examples
    --------
    >>> is_snake_case("slip_ratio"), is_snake_case("SlipRatio")
    (True, False)
    """
    return isinstance(name, str) and bool(_SNAKE.match(name))


def is_real_number(value: object) -> TypeGuard[numbers.Real]:
    """True for Python and numpy real numbers, but not for booleans (a ``true`` in a study is no 1).

    Examples
    --------
    >>> is_real_number(2), is_real_number(np.float32(0.5)), is_real_number(True), is_real_number("1")
    (True, True, False, False)
    """
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def contract_problems(ds: xr.Dataset, n_samples: int | None = None) -> list[str]:
    """List every way ``ds`` breaks the output contract (empty when it conforms).

    Parameters
    ----------
    ds
        A backend's output.
    n_samples
        The expected length of the ``sample`` dim, if known.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0], {"units": "m"})})
    >>> contract_problems(ds, n_samples=2)
    []
    >>> contract_problems(ds.rename(x="X"))
    ["variable 'X' is not snake_case"]
    """
    problems: list[str] = []
    if not isinstance(ds, xr.Dataset):
        return [f"output must be an xarray.Dataset, got {type(ds).__name__}"]
    if SAMPLE not in ds.dims:
        problems.append(f"output has no {SAMPLE!r} dim (dims: {list(ds.dims)})")
    elif n_samples is not None and ds.sizes[SAMPLE] != n_samples:
        problems.append(f"output has {ds.sizes[SAMPLE]} samples, expected {n_samples}")
    for name in list(ds.dims) + list(ds.data_vars):
        if not is_snake_case(name):
            problems.append(f"{'dim' if name in ds.dims else 'variable'} {name!r} is not snake_case")
    for name, var in ds.data_vars.items():
        if name == STATUS:
            problems.extend(_status_problems(var))
            continue
        if SAMPLE not in var.dims:
            problems.append(f"variable {name!r} has no {SAMPLE!r} dim (dims: {list(var.dims)})")
        if not isinstance(var.attrs.get("units"), str):
            problems.append(f"variable {name!r} has no attrs['units'] string")
        if not np.issubdtype(var.dtype, np.number) and var.dtype != bool:
            problems.append(f"variable {name!r} is not numeric (dtype {var.dtype})")
    return problems


def _status_problems(status: xr.DataArray) -> list[str]:
    problems = []
    if status.dims != (SAMPLE,):
        problems.append(f"{STATUS!r} must have dims ('sample',), got {status.dims}")
    if status.dtype.kind not in "UO":
        problems.append(f"{STATUS!r} must hold strings, got dtype {status.dtype}")
    elif any(not isinstance(v, str) or not v for v in status.values.ravel()):
        problems.append(f"{STATUS!r} values must be non-empty strings ('ok' or a reason)")
    return problems


def ok_mask(ds: xr.Dataset) -> xr.DataArray:
    """Boolean per sample: the run succeeded and every numeric output is finite.

    A sample counts as failed when its ``status`` is not ``"ok"`` or any of its numeric
    outputs is NaN or infinite, so a backend that silently returns NaN is caught too.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset({"y": ("sample", [1.0, np.nan, 3.0], {"units": "1"})})
    >>> ok_mask(ds).values.tolist()
    [True, False, True]
    """
    ok = xr.DataArray(np.ones(ds.sizes[SAMPLE], dtype=bool), dims=SAMPLE)
    if SAMPLE in ds.coords:
        ok = ok.assign_coords({SAMPLE: ds[SAMPLE]})
    if STATUS in ds:
        ok = ok & (ds[STATUS] == OK)
    for name, var in ds.data_vars.items():
        if name == STATUS or not np.issubdtype(var.dtype, np.number):
            continue
        other = [d for d in var.dims if d != SAMPLE]
        ok = ok & xr.apply_ufunc(np.isfinite, var).all(dim=other)
    return ok


def failure_reasons(ds: xr.Dataset) -> list[str]:
    """One reason string per sample: ``"ok"``, the backend's status, or ``"non-finite output"``."""
    ok = ok_mask(ds).values
    status = ds[STATUS].values if STATUS in ds else np.full(ds.sizes[SAMPLE], OK, dtype=object)
    return [
        OK if good else (str(st) if st != OK else "non-finite output")
        for good, st in zip(ok, status, strict=True)
    ]


def require_names(names: Iterable[str], where: str) -> None:
    """Raise ``ValueError`` naming the first name in ``names`` that is not snake_case."""
    for name in names:
        if not is_snake_case(name):
            raise ValueError(f"{where}: name {name!r} is not snake_case")
