"""A terrain from an elevation grid (a DEM), read from netCDF or GeoTIFF and interpolated C1.

Files
-----
netCDF (``.nc``), read with :func:`xarray.open_dataset`: a 2-D variable (default ``elevation``)
over the coordinates ``x`` and ``y`` (dimension order free), each with ``units`` in metres
(``m``, ``metre(s)``, ``meter(s)``).

GeoTIFF (``.tif``, ``.tiff``), read with :func:`rioxarray.open_rasterio`: the first band, in a
*projected* CRS whose linear unit is the metre; ``x``/``y`` are the CRS's easting and northing.
A geographic CRS (degrees) is refused: reproject it first (``gdalwarp -t_srs EPSG:...`` or
``rioxarray``'s ``.rio.reproject``). A ``units`` tag, when present, must be metres; without one
the heights are taken as metres. The nodata value reads as NaN.

Both: the grid must be uniform in ``x`` and in ``y`` (cell sizes may differ between the two), have
at least 4 points each way, and hold no NaN inside the area driven (the whole map unless an
``area`` is given, in which case the map is cropped to it plus a margin of two cells). A
decreasing axis (GeoTIFF rows run north to south) is flipped. Every problem is one
:class:`~uqmob_terrain.protocol.TerrainError` naming the file and what is wrong.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import xarray as xr

from uqmob.errors import did_you_mean
from uqmob_terrain.interpolation import METHODS, GridInterpolant, Method
from uqmob_terrain.protocol import Array, TerrainError, normal_from_gradient
from uqmob_terrain.raster import METRE_UNITS, NETCDF_SUFFIXES, is_metres, read_netcdf_variable, xy_increasing

GEOTIFF_SUFFIXES = (".tif", ".tiff")
#: Relative spread of the cell sizes along an axis above which the grid is not uniform (float32
#: coordinates of a 0.25 m grid a few km from the origin scatter by ~1e-6 of a cell).
UNIFORM_RTOL = 1e-4
#: Cells kept around a requested area, so the 4 x 4 stencil at its edge reads real data.
AREA_MARGIN_CELLS = 2


class HeightmapTerrain:
    """A terrain ``z = h(x, y)`` interpolated from heights on a uniform grid.

    Parameters
    ----------
    x, y : array_like
        Increasing, uniformly spaced grid coordinates [m] (at least 4 each).
    elevation : array_like, shape (len(x), len(y))
        Heights [m], finite.
    method : {"cubic-convolution", "spline"}
        Interpolant, see :mod:`uqmob_terrain.interpolation`.
    source : str
        Where the heights came from, for messages and reports.

    Examples
    --------
    >>> x, y = np.linspace(0.0, 10.0, 41), np.linspace(-5.0, 5.0, 41)
    >>> terrain = HeightmapTerrain(x, y, 0.1 * y[None, :] + 0.0 * x[:, None])
    >>> round(float(terrain.height(3.3, 2.0)), 12)
    0.2
    >>> terrain.inside(np.array([5.0, 10.5]), 0.0).tolist()
    [True, False]
    """

    def __init__(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        elevation: npt.ArrayLike,
        method: Method = "cubic-convolution",
        source: str = "heights given as arrays",
    ) -> None:
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        self.elevation = np.asarray(elevation, dtype=np.float64)
        self.source = source
        problems = grid_problems(self.x, self.y, self.elevation)
        if problems:
            raise TerrainError(f"{source}: " + "; ".join(problems))
        self.method = method
        self._interpolant = GridInterpolant(self.x, self.y, self.elevation, method)
        self._padded: Array | None = None  # Keys' padded grid for the compiled kernel, on first use

    def __repr__(self) -> str:
        return (
            f"HeightmapTerrain({self.source}: x [{self.x[0]:g}, {self.x[-1]:g}] m, "
            f"y [{self.y[0]:g}, {self.y[-1]:g}] m, {len(self.x)} x {len(self.y)}, {self.method})"
        )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the map [m]."""
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])

    def height(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Interpolated ground height [m]."""
        return self._interpolant.evaluate(x, y)[0]

    def gradient(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Interpolated ``(dh/dx, dh/dy)`` on the last axis."""
        return self._interpolant.evaluate(x, y)[1]

    def normal(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Unit normal out of the ground on the last axis."""
        return normal_from_gradient(self._interpolant.evaluate(x, y)[1])

    def height_and_normal(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[Array, Array]:
        """Height and unit normal from one interpolation pass (what a rover step needs).

        Cubic convolution runs compiled (:mod:`uqmob_terrain.keys_kernel`, the same interpolant
        to round-off, about ten times faster on a rover step's samples x wheels).
        """
        if self.method != "cubic-convolution":
            h, g = self._interpolant.evaluate(x, y)
            return h, normal_from_gradient(g)
        from uqmob_terrain.keys_kernel import keys_height_normal

        if self._padded is None:
            from uqmob.fields.cubic_convolution import keys_pad

            self._padded = np.ascontiguousarray(keys_pad(keys_pad(self.elevation, 0), 1))
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        shape = xa.shape
        hx = float((self.x[-1] - self.x[0]) / (len(self.x) - 1))
        hy = float((self.y[-1] - self.y[0]) / (len(self.y) - 1))
        h, n = keys_height_normal(
            self._padded, float(self.x[0]), float(self.y[0]), hx, hy, len(self.x), len(self.y),
            np.ascontiguousarray(xa.ravel()), np.ascontiguousarray(ya.ravel()),
        )  # fmt: skip
        return h.reshape(shape), n.reshape((*shape, 3))

    def inside(self, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """True where ``(x, y)`` lies on the map (edges included)."""
        x0, x1, y0, y1 = self.bounds
        xa, ya = np.asarray(x), np.asarray(y)
        return np.asarray((xa >= x0) & (xa <= x1) & (ya >= y0) & (ya <= y1))

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        variable: str = "elevation",
        area: Sequence[float] | None = None,
        method: Method = "cubic-convolution",
    ) -> HeightmapTerrain:
        """Read a heightmap from netCDF or GeoTIFF (see the module docstring for what is checked).

        Parameters
        ----------
        path : str or Path
            ``.nc`` (netCDF) or ``.tif``/``.tiff`` (GeoTIFF) file.
        variable : str
            The elevation variable of a netCDF file (a GeoTIFF's first band is used).
        area : (x_min, x_max, y_min, y_max), optional
            The area driven [m]: NaNs are only refused there and the map is cropped to it.
        method : {"cubic-convolution", "spline"}
            Interpolant.

        Raises
        ------
        TerrainError
            One message naming the file and what is wrong.
        """
        path = Path(path)
        x, y, z = read_elevation(path, variable)
        return cls(*_crop_and_check(path, variable, x, y, z, area), method=method, source=str(path))


def grid_problems(x: Array, y: Array, z: Array) -> list[str]:
    """What makes ``(x, y, z)`` unusable as a heightmap (empty if usable).

    Examples
    --------
    >>> grid_problems(np.array([0.0, 1.0, 3.0, 4.0]), np.arange(4.0), np.zeros((4, 4)))
    ['x is not uniformly spaced (cells from 1 to 2 m); resample the map to a uniform grid']
    """
    problems = []
    for name, axis in (("x", x), ("y", y)):
        if axis.ndim != 1 or axis.size < 4:
            problems.append(f"{name} must be 1-D with at least 4 points, got shape {axis.shape}")
            continue
        if not np.all(np.isfinite(axis)):
            problems.append(f"{name} has non-finite coordinates")
            continue
        step = np.diff(axis)
        if not np.all(step > 0):
            problems.append(f"{name} must be strictly increasing")
        elif step.max() - step.min() > UNIFORM_RTOL * step.mean():
            problems.append(
                f"{name} is not uniformly spaced (cells from {step.min():.6g} to {step.max():.6g} m); "
                "resample the map to a uniform grid"
            )
    if not problems and z.shape != (x.size, y.size):
        problems.append(f"elevation has shape {z.shape}, expected (len(x), len(y)) = {(x.size, y.size)}")
    if not problems and not np.all(np.isfinite(z)):
        problems.append(f"elevation has {int(np.sum(~np.isfinite(z)))} NaN or infinite values")
    return problems


def read_elevation(path: Path, variable: str = "elevation") -> tuple[Array, Array, Array]:
    """``x``, ``y`` (increasing) and heights ``z[i, j]`` from a netCDF or GeoTIFF file, units checked."""
    if not path.is_file():
        raise TerrainError(f"terrain file {path}: not found")
    suffix = path.suffix.lower()
    if suffix in NETCDF_SUFFIXES:
        da = _read_netcdf(path, variable)
    elif suffix in GEOTIFF_SUFFIXES:
        da = _read_geotiff(path)
    else:
        raise TerrainError(
            f"terrain file {path}: unknown format {suffix!r}; allowed: netCDF "
            f"({', '.join(NETCDF_SUFFIXES)}) or GeoTIFF ({', '.join(GEOTIFF_SUFFIXES)})"
        )
    da = xy_increasing(da)
    return (
        np.asarray(da["x"].values, dtype=np.float64),
        np.asarray(da["y"].values, dtype=np.float64),
        np.asarray(da.values, dtype=np.float64),
    )


def _read_netcdf(path: Path, variable: str) -> xr.DataArray:
    da = read_netcdf_variable(path, variable, "terrain file")
    problems = []
    if set(da.dims) != {"x", "y"}:
        problems.append(f"variable {variable!r} has dims {da.dims}, must be ('y', 'x') or ('x', 'y')")
    else:
        for name in ("x", "y"):
            if name not in da.coords:
                problems.append(f"coordinate {name!r} is missing")
            elif not is_metres(da[name].attrs.get("units")):
                problems.append(
                    f"coordinate {name!r} has units {da[name].attrs.get('units')!r}, must be metres "
                    f"({', '.join(METRE_UNITS)}); a projected map in metres is needed"
                )
    if not is_metres(da.attrs.get("units")):
        problems.append(
            f"variable {variable!r} has units {da.attrs.get('units')!r}, must be metres "
            f"({', '.join(METRE_UNITS)})"
        )
    if problems:
        raise TerrainError(f"terrain file {path}: " + "; ".join(problems))
    return da


def _read_geotiff(path: Path) -> xr.DataArray:
    import rioxarray  # imported here: only GeoTIFF users pay for GDAL's start-up

    try:
        with warnings.catch_warnings():
            # rioxarray 0.19 multiplies affine transforms with `*`, which affine 3 deprecates.
            warnings.filterwarnings("ignore", category=PendingDeprecationWarning, module="rioxarray")
            da = rioxarray.open_rasterio(path, masked=True)
            assert isinstance(da, xr.DataArray)
            da.coords  # noqa: B018  (the coordinates are computed here, under the filter)
    except Exception as exc:  # rasterio raises its own errors for a file it cannot read
        raise TerrainError(f"terrain file {path}: cannot be read as GeoTIFF ({exc})") from exc
    crs = da.rio.crs
    if crs is None:
        raise TerrainError(
            f"terrain file {path}: the GeoTIFF has no CRS; a projected CRS in metres is needed"
        )
    if crs.is_geographic:
        raise TerrainError(
            f"terrain file {path}: geographic CRS {crs.to_string()} (longitude/latitude in degrees) is not "
            "supported; reproject the map to a projected CRS in metres (e.g. UTM, with gdalwarp -t_srs or "
            "rioxarray's .rio.reproject)"
        )
    if not crs.is_projected or not is_metres(crs.linear_units):
        raise TerrainError(
            f"terrain file {path}: CRS {crs.to_string()} has linear units {crs.linear_units!r}; "
            "a projected CRS in metres is needed"
        )
    units = da.attrs.get("units")
    if units is not None and not is_metres(units):
        raise TerrainError(f"terrain file {path}: elevation units {units!r}, must be metres")
    return da.isel(band=0, drop=True).load()


def _crop_and_check(
    path: Path, variable: str, x: Array, y: Array, z: Array, area: Sequence[float] | None
) -> tuple[Array, Array, Array]:
    where = "the map"
    if area is not None:
        x0, x1, y0, y1 = (float(a) for a in area)
        if not (x[0] <= x0 <= x1 <= x[-1] and y[0] <= y0 <= y1 <= y[-1]):
            raise TerrainError(
                f"terrain file {path}: the area driven x [{x0:g}, {x1:g}], y [{y0:g}, {y1:g}] m is not "
                f"inside the map x [{x[0]:g}, {x[-1]:g}], y [{y[0]:g}, {y[-1]:g}] m"
            )
        i0 = max(int(np.searchsorted(x, x0, side="right")) - 1 - AREA_MARGIN_CELLS, 0)
        i1 = min(int(np.searchsorted(x, x1, side="left")) + 1 + AREA_MARGIN_CELLS, x.size)
        j0 = max(int(np.searchsorted(y, y0, side="right")) - 1 - AREA_MARGIN_CELLS, 0)
        j1 = min(int(np.searchsorted(y, y1, side="left")) + 1 + AREA_MARGIN_CELLS, y.size)
        x, y, z = x[i0:i1], y[j0:j1], z[i0:i1, j0:j1]
        where = (
            f"the area driven (x [{x0:g}, {x1:g}], y [{y0:g}, {y1:g}] m, "
            f"with {AREA_MARGIN_CELLS} cells of margin)"
        )
    bad = ~np.isfinite(z)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise TerrainError(
            f"terrain file {path}: variable {variable!r} has {int(bad.sum())} NaN (missing) heights in "
            f"{where}, the first at x = {x[i]:g} m, y = {y[j]:g} m; fill them or drive elsewhere"
        )
    return x, y, z


def check_method(method: str) -> str | None:
    """A problem line for an unknown interpolation method, or None."""
    if method in METHODS:
        return None
    return f"interpolation = {method!r}: must be one of {', '.join(METHODS)}{did_you_mean(method, METHODS)}"
