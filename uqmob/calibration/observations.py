"""What was observed: telemetry of some outputs over time, read from CSV or netCDF and checked.

An observation file holds a time coordinate in seconds and one variable per observed output,
named as the backend names its outputs (``x``, ``y``, ``yaw``, ``slip_ratio``, ...):

- **CSV**: a header row, a ``time`` (or ``time_s``) column, then one column per output. A header
  may carry units in brackets, ``x [m]``; they are then checked against the backend's. An output
  with a ``wheel`` dim is given per wheel as ``slip_ratio[front_left]`` (units after it:
  ``slip_ratio[front_left] [1]``). Empty cells are missing observations, left out of the
  likelihood.
- **netCDF**: a ``time`` dim (seconds) and variables with dims ``(time,)`` or ``(time, wheel)``,
  units in ``attrs["units"]``; NaN is a missing observation.

The model's outputs are compared at the observed times by linear interpolation in time (the
times must lie inside the simulated span).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, TIME, WHEEL, is_snake_case
from uqmob.errors import UserInputError

# "x", "x [m]", "slip_ratio[front_left]", "slip_ratio[front_left] [1]": a wheel bracket is attached to
# the name, a units bracket follows a space
_HEADER = re.compile(r"^(?P<name>[A-Za-z0-9_]+)(\[(?P<wheel>[A-Za-z0-9_]+)\])?(\s+\[(?P<units>[^\]]*)\])?$")
TIME_COLUMNS = ("time", "time_s")


@dataclass(frozen=True)
class Observations:
    """Observed outputs over time, as a Dataset with a ``time`` dim (and ``wheel`` where needed).

    Attributes
    ----------
    data
        One variable per observed output; NaN marks a missing observation.
    source
        Where the observations came from, for messages.

    Examples
    --------
    >>> obs = Observations(xr.Dataset({"x": ("time", [0.0, 1.0, np.nan])}, coords={"time": [0, 1, 2]}))
    >>> obs.n_observations, obs.labels
    (2, ['x at t = 0 s', 'x at t = 1 s'])
    """

    data: xr.Dataset
    source: str = "<observations>"

    @property
    def outputs(self) -> tuple[str, ...]:
        return tuple(str(v) for v in self.data.data_vars)

    def _stacked(self) -> list[tuple[str, xr.DataArray]]:
        return [(name, self.data[name]) for name in self.outputs]

    @property
    def values(self) -> np.ndarray:
        """The observed values that are present, flattened output by output, time by time."""
        flat = np.concatenate([np.asarray(da.values, dtype=float).ravel() for _, da in self._stacked()])
        return flat[np.isfinite(flat)]

    @property
    def n_observations(self) -> int:
        return int(self.values.size)

    @property
    def output_of_each(self) -> np.ndarray:
        """The output name of every present observation (aligned with :attr:`values`)."""
        names = []
        for name, da in self._stacked():
            present = np.isfinite(np.asarray(da.values, dtype=float).ravel())
            names.extend([name] * int(present.sum()))
        return np.asarray(names, dtype=object)

    @property
    def time_of_each(self) -> np.ndarray:
        """The time [s] of every present observation (aligned with :attr:`values`)."""
        times = []
        for _, da in self._stacked():
            t = np.asarray(da[TIME].values, dtype=float).reshape((-1,) + (1,) * (da.ndim - 1))
            present = np.isfinite(np.asarray(da.values, dtype=float))
            times.append(np.broadcast_to(t, da.shape)[present])
        return np.concatenate(times)

    @property
    def labels(self) -> list[str]:
        """A readable label of every present observation: ``"x at t = 2 s"``."""
        labels = []
        for name, da in self._stacked():
            values = np.asarray(da.values, dtype=float)
            times = np.asarray(da[TIME].values, dtype=float)
            for index in np.ndindex(values.shape):
                if not math.isfinite(values[index]):
                    continue
                wheel = f"[{da[WHEEL].values[index[1]]}]" if WHEEL in da.dims else ""
                labels.append(f"{name}{wheel} at t = {times[index[0]]:g} s")
        return labels

    def model_values(self, runs: xr.Dataset) -> np.ndarray:
        """The model's value of every present observation, ``(n_samples, n_observations)``.

        ``runs`` holds the backend's outputs over its own time grid; they are interpolated
        linearly to the observed times.
        """
        columns = []
        for name, da in self._stacked():
            model = runs[name]
            if WHEEL in da.dims:
                model = model.sel({WHEEL: da[WHEEL].values})
            at = model.interp({TIME: da[TIME].values}).transpose(SAMPLE, *da.dims)
            n = at.sizes[SAMPLE]
            present = np.isfinite(np.asarray(da.values, dtype=float).ravel())
            columns.append(np.asarray(at.values, dtype=float).reshape(n, -1)[:, present])
        return np.concatenate(columns, axis=1)

    def check_against(self, runs: xr.Dataset, where: str = "") -> None:
        """Raise :class:`UserInputError` if an observed output, wheel, unit or time does not match ``runs``.

        Every mismatch is reported at once.
        """
        prefix = f"{where or self.source}: "
        problems = []
        for name, da in self._stacked():
            if name not in runs:
                known = ", ".join(sorted(str(v) for v in runs.data_vars if v != "status"))
                problems.append(f"{prefix}observed output {name!r} is not an output of the backend ({known})")
                continue
            model = runs[name]
            units_obs, units_model = da.attrs.get("units"), model.attrs.get("units")
            if units_obs is not None and units_model is not None and str(units_obs) != str(units_model):
                problems.append(
                    f"{prefix}{name}: units {units_obs!r} differ from the backend's {units_model!r}"
                )
            if WHEEL in da.dims:
                if WHEEL not in model.dims:
                    problems.append(f"{prefix}{name}: observed per wheel, but the backend's has no wheel dim")
                else:
                    missing = sorted(set(map(str, da[WHEEL].values)) - set(map(str, model[WHEEL].values)))
                    if missing:
                        problems.append(f"{prefix}{name}: unknown wheel(s) {', '.join(missing)}")
            elif WHEEL in model.dims:
                wheels = ", ".join(map(str, model[WHEEL].values))
                problems.append(f"{prefix}{name}: the backend gives it per wheel ({wheels}): name the wheel")
            if TIME not in model.dims:
                problems.append(f"{prefix}{name}: the backend's output has no time dim")
                continue
            t_model = np.asarray(model[TIME].values, dtype=float)
            t_obs = np.asarray(da[TIME].values, dtype=float)
            outside = t_obs[(t_obs < t_model.min() - 1e-9) | (t_obs > t_model.max() + 1e-9)]
            if outside.size:
                problems.append(
                    f"{prefix}{name}: observed at t = {outside[0]:g} s, outside the simulated "
                    f"{t_model.min():g} to {t_model.max():g} s (lengthen duration_s)"
                )
        if problems:
            raise UserInputError("\n".join(problems))


def read_observations(path: str | Path) -> Observations:
    """Read and check an observation file (CSV or netCDF); see the module docstring.

    Raises
    ------
    UserInputError
        Naming the file and every problem: no time column, times not increasing, non-numeric
        or non-finite values, names that are not snake_case, no observed output.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "obs.csv"
    >>> _ = path.write_text("time,x [m],y [m]\\n0,0.0,0.0\\n2,0.31,-0.02\\n")
    >>> obs = read_observations(path)
    >>> obs.outputs, obs.data["x"].attrs["units"], obs.n_observations
    (('x', 'y'), 'm', 4)
    >>> _ = path.write_text("t,x\\n0,1\\n")
    >>> read_observations(path)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: ...obs.csv: no time column: name one 'time' or 'time_s' (seconds); ...
    """
    path = Path(path)
    if not path.is_file():
        raise UserInputError(f"{path}: no such observation file")
    if path.suffix.lower() in (".nc", ".nc4", ".netcdf", ".h5"):
        data = _read_netcdf(path)
    elif path.suffix.lower() in (".csv", ".txt"):
        data = _read_csv(path)
    else:
        raise UserInputError(f"{path}: unknown observation format {path.suffix!r}; give a .csv or .nc file")
    problems = _data_problems(data)
    if problems:
        raise UserInputError("\n".join(f"{path}: {p}" for p in problems))
    return Observations(data, str(path))


def _read_csv(path: Path) -> xr.Dataset:
    import pandas as pd

    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except (ValueError, OSError) as exc:
        raise UserInputError(f"{path}: not a readable CSV file: {exc}") from exc
    columns = [str(c).strip() for c in frame.columns]
    time_column = next((c for c in columns if c in TIME_COLUMNS), None)
    if time_column is None:
        raise UserInputError(
            f"{path}: no time column: name one 'time' or 'time_s' (seconds); columns: {', '.join(columns)}"
        )
    frame.columns = columns
    time = _numbers(frame[time_column], path, time_column)
    variables: dict[str, dict[str, tuple[np.ndarray, str | None]]] = {}
    problems = []
    for column in columns:
        if column == time_column:
            continue
        match = _HEADER.match(column)
        if match is None or not is_snake_case(match["name"]):
            problems.append(
                f"column {column!r}: name outputs snake_case, as 'x', 'x [m]' or 'sinkage[front_left] [m]'"
            )
            continue
        wheel = match["wheel"] or ""
        variables.setdefault(match["name"], {})[wheel] = (
            _numbers(frame[column], path, column),
            match["units"],
        )
    if problems:
        raise UserInputError("\n".join(f"{path}: {p}" for p in problems))
    data_vars = {}
    for name, by_wheel in variables.items():
        units = {u for _, u in by_wheel.values() if u is not None}
        if len(units) > 1:
            raise UserInputError(f"{path}: {name}: columns give different units {sorted(units)}")
        attrs = {"units": units.pop()} if units else {}
        if "" in by_wheel and len(by_wheel) > 1:
            raise UserInputError(f"{path}: {name}: give it either per wheel or without a wheel, not both")
        if "" in by_wheel:
            data_vars[name] = xr.Variable(TIME, by_wheel[""][0], attrs)
        else:
            wheels = list(by_wheel)
            stacked = np.stack([by_wheel[w][0] for w in wheels], axis=1)
            data_vars[name] = xr.Variable((TIME, WHEEL), stacked, attrs)
    coords: dict[str, object] = {TIME: time}
    wheel_names = [w for by_wheel in variables.values() for w in by_wheel if w]
    if wheel_names:
        order = list(dict.fromkeys(wheel_names))
        if any(list(by) != order for by in variables.values() if "" not in by):
            raise UserInputError(
                f"{path}: give every per-wheel output for the same wheels, in the same order"
            )
        coords[WHEEL] = np.asarray(order, dtype=object)
    return xr.Dataset(data_vars, coords=coords)


def _numbers(column: object, path: Path, name: str) -> np.ndarray:
    import pandas as pd

    values = pd.to_numeric(column, errors="coerce")  # type: ignore[call-overload]
    raw = np.asarray(column, dtype=object)
    bad = [
        v
        for v, n in zip(raw.tolist(), np.asarray(values).tolist(), strict=True)
        if pd.notna(v) and not np.isfinite(n)
    ]
    if bad:
        raise UserInputError(f"{path}: column {name!r}: {bad[0]!r} is not a finite number")
    return np.asarray(values, dtype=float)


def _read_netcdf(path: Path) -> xr.Dataset:
    try:
        with xr.open_dataset(path) as ds:
            data = ds.load()
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{path}: not a readable netCDF file: {exc}") from exc
    if TIME not in data.dims:
        raise UserInputError(
            f"{path}: no 'time' dim (seconds); dims: {', '.join(map(str, data.dims)) or 'none'}"
        )
    extra = [
        str(v) for v in data.data_vars if not set(data[v].dims) <= {TIME, WHEEL} or TIME not in data[v].dims
    ]
    if extra:
        raise UserInputError(f"{path}: variables {', '.join(extra)} must have dims (time,) or (time, wheel)")
    return data.transpose(TIME, ...)


def _data_problems(data: xr.Dataset) -> list[str]:
    problems = []
    time = np.asarray(data[TIME].values, dtype=float)
    if time.size == 0:
        problems.append("no observations (no rows)")
    elif np.any(~np.isfinite(time)):
        problems.append("time: every time must be a finite number of seconds")
    elif np.any(np.diff(time) <= 0):
        problems.append("time: must increase strictly from row to row")
    if not data.data_vars:
        problems.append("no observed output: add columns named as the backend's outputs (x, y, ...)")
    for name in data.data_vars:
        if not is_snake_case(name):
            problems.append(f"{name!r}: output names are snake_case")
        elif not np.issubdtype(data[name].dtype, np.number):
            problems.append(f"{name}: values must be numbers")
        elif np.all(np.isnan(np.asarray(data[name].values, dtype=float))):
            problems.append(f"{name}: has no value at all")
        elif np.any(np.isinf(np.asarray(data[name].values, dtype=float))):
            problems.append(f"{name}: infinite values")
    return problems
