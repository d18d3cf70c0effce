"""Reading a 2-D map over ``x``, ``y`` in metres: the checks the elevation and soil maps share.

One test of "metres" (:func:`is_metres`: case and surrounding spaces ignored), one netCDF reader
of a named variable (:func:`read_netcdf_variable`), and one orientation (:func:`xy_increasing`:
dims ``(x, y)``, each axis increasing, a decreasing one flipped as GeoTIFF rows run north to south).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import xarray as xr

from uqmob.errors import did_you_mean
from uqmob_terrain.protocol import TerrainError

METRE_UNITS = ("m", "metre", "metres", "meter", "meters")
NETCDF_SUFFIXES = (".nc", ".nc4", ".netcdf", ".cdf")


def is_metres(units: Any) -> bool:
    """Whether a ``units`` attribute names the metre.

    Examples
    --------
    >>> is_metres(" Metres"), is_metres("km"), is_metres(None)
    (True, False, False)
    """
    return isinstance(units, str) and units.strip().lower() in METRE_UNITS


def open_netcdf(path: Path, what: str) -> xr.Dataset:
    """``xarray.open_dataset(path)``, a file it cannot read one :class:`TerrainError` naming ``what``."""
    try:
        return xr.open_dataset(path)
    except Exception as exc:  # a corrupt file raises whatever its engine raises
        raise TerrainError(f"{what} {path}: cannot be read as netCDF ({exc})") from exc


def read_netcdf_variable(path: Path, variable: str, what: str) -> xr.DataArray:
    """The loaded ``variable`` of the netCDF file ``path``; ``what`` names the file in errors.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "map.nc"
    >>> xr.Dataset({"elevation": (("x", "y"), [[0.0]])}).to_netcdf(path)
    >>> read_netcdf_variable(path, "elevatoin", "terrain file")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob_terrain.protocol.TerrainError: terrain file ...map.nc: no variable 'elevatoin'...; ...: elevation
    """
    with open_netcdf(path, what) as ds:
        if variable not in ds.data_vars:
            names = [str(n) for n in ds.data_vars]
            raise TerrainError(
                f"{what} {path}: no variable {variable!r}{did_you_mean(variable, names)}; "
                f"variables in the file: {', '.join(names) or 'none'}"
            )
        return ds[variable].load()


def xy_increasing(da: xr.DataArray) -> xr.DataArray:
    """``da`` over dims ``(x, y)`` with both coordinates increasing (a decreasing axis flipped).

    Examples
    --------
    >>> da = xr.DataArray([[1, 2], [3, 4]], dims=("y", "x"), coords={"y": [1.0, 0.0], "x": [0.0, 1.0]})
    >>> xy_increasing(da).values.tolist()
    [[3, 1], [4, 2]]
    """
    da = da.transpose("x", "y")
    for name in ("x", "y"):
        if da.sizes[name] >= 2 and float(da[name][1] - da[name][0]) < 0:
            da = da.isel({name: slice(None, None, -1)})
    return da


__all__ = [
    "METRE_UNITS",
    "NETCDF_SUFFIXES",
    "is_metres",
    "open_netcdf",
    "read_netcdf_variable",
    "xy_increasing",
]
