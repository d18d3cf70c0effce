"""The last time step of a column layout, and ``summary.json`` values with a ``[low, high]`` bound.

Intervals and second-order indices are reported where ``summary.json`` reports the statistics, at
the last time step; computing them there only keeps a bootstrap cheap for long time series.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import TIME
from uqmob.pce.fit import ColumnLayout
from uqmob.store import finite_or_none

#: The dim of an interval's two ends, coordinate ``["lower", "upper"]``.
BOUND = "bound"


def final_step_layout(layout: ColumnLayout) -> tuple[np.ndarray, ColumnLayout]:
    """Indices of the columns at the last ``time`` step, and the layout of just those columns.

    Examples
    --------
    >>> y = (("sample", "time"), np.arange(6.0).reshape(2, 3))
    >>> ds = xr.Dataset({"y": y, "z": ("sample", [1.0, 2.0])})
    >>> _, layout = ColumnLayout.stack(ds, ("y", "z"))
    >>> columns, last = final_step_layout(layout)
    >>> columns.tolist(), [t.dims for t in last.templates]
    ([2, 3], [(), ()])
    """
    columns: list[np.ndarray] = []
    slices, templates = [], []
    start = 0
    for sl, template in zip(layout.slices, layout.templates, strict=True):
        index = np.arange(sl.start, sl.stop).reshape(template.shape)
        if TIME in template.dims:
            axis = template.dims.index(TIME)
            index = np.take(index, -1, axis=axis)
            template = template.isel({TIME: -1})
        flat = np.asarray(index).ravel()
        columns.append(flat)
        slices.append(slice(start, start + flat.size))
        start += flat.size
        templates.append(template)
    return np.concatenate(columns), ColumnLayout(layout.names, tuple(slices), tuple(templates))


def percentile_interval(draws: np.ndarray, level: float = 0.95) -> np.ndarray:
    """``(2, ...)`` percentile-bootstrap interval of ``draws`` ``(n_boot, ...)``, NaN draws ignored.

    Examples
    --------
    >>> percentile_interval(np.arange(101.0)[:, None]).ravel().round(6).tolist()
    [2.5, 97.5]
    """
    tail = 100 * (1 - level) / 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns (deterministic) stay NaN
        return np.nanpercentile(draws, [tail, 100 - tail], axis=0)


def nested_bounds(da: xr.DataArray) -> Any:
    """A summary value whose innermost level is ``[low, high]`` (dim :data:`BOUND` last).

    Examples
    --------
    >>> da = xr.DataArray([[0.1, 0.3], [0.5, 0.7]], dims=("parameter", "bound"),
    ...                   coords={"parameter": ["a", "b"]})
    >>> nested_bounds(da)
    {'a': [0.1, 0.3], 'b': [0.5, 0.7]}
    """
    if TIME in da.dims:
        da = da.isel({TIME: -1})
    da = da.transpose(..., BOUND)
    if da.ndim == 1:
        return [finite_or_none(float(v)) for v in da.values]
    dim = da.dims[0]
    labels = da[dim].values if dim in da.coords else range(da.sizes[dim])
    return {str(label): nested_bounds(da.isel({dim: i})) for i, label in enumerate(labels)}


def nested_values(da: xr.DataArray) -> Any:
    """A summary value: numbers (``None`` when not finite) nested by coordinate value."""
    if TIME in da.dims:
        da = da.isel({TIME: -1})
    if da.ndim == 0:
        return finite_or_none(float(da))
    dim = da.dims[0]
    labels = da[dim].values if dim in da.coords else range(da.sizes[dim])
    return {str(label): nested_values(da.isel({dim: i})) for i, label in enumerate(labels)}
