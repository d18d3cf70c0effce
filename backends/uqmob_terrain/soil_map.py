"""Soil that varies over the map: a raster of soil classes, or a raster per soil field.

:class:`SoilClassMap`
    Integer class indices on a uniform grid and a table from class to soil (a preset name, a soil
    table or a :class:`~uqmob_terramechanics.soil.Soil`). A point takes the class of the nearest
    cell centre (classes are categories: they are never interpolated); points beyond the map take
    the class of the nearest edge cell. A map of one class gives that soil's numbers exactly.
:class:`SoilFieldMaps`
    A base soil and, for some of its numeric fields, a raster of values, interpolated bilinearly
    (soil numbers need no smooth derivative, and bilinear never overshoots a patch's values).

Both return, for points of any shape ``S``, one :class:`~uqmob_terramechanics.soil.Soil` whose
numeric fields are arrays of shape ``S``: what the terrain models take for a batch of wheels.

File formats (netCDF): a variable over ``x`` and ``y`` in metres (as for heightmaps), integer
classes for a class map (``units`` ``1`` or absent), or one variable per soil field named after it
with the field's units (``cohesion`` in ``Pa``, ``friction_angle`` in ``deg``, ...).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import xarray as xr
from scipy.interpolate import RegularGridInterpolator

from uqmob.errors import UserInputError, did_you_mean
from uqmob_terrain.heightmap import grid_problems
from uqmob_terrain.protocol import Array, TerrainError
from uqmob_terrain.raster import NETCDF_SUFFIXES, is_metres, open_netcdf, read_netcdf_variable, xy_increasing
from uqmob_terramechanics.soil import NUMERIC_FIELDS, Soil, get_soil, soil_fields


def _axis_index(coord: Array, values: Array) -> npt.NDArray[np.intp]:
    """Index of the nearest grid point on a uniform axis, clamped to the axis."""
    step = (coord[-1] - coord[0]) / (coord.size - 1)
    return np.clip(np.rint((values - coord[0]) / step), 0, coord.size - 1).astype(np.intp)


class SoilClassMap:
    """Soil classes on a uniform grid and the soil of each class.

    Parameters
    ----------
    x, y : array_like
        Increasing uniform grid coordinates [m] (at least 4 each).
    classes : array_like of int, shape (len(x), len(y))
        The class of each cell.
    table : mapping from class (int, or its decimal string as TOML keys are) to soil
        A preset name, a soil table (see :func:`uqmob_terramechanics.soil.get_soil`) or a ``Soil``.
        All soils must use the same pressure-sinkage form.
    source : str
        Where the map came from, for messages.

    Examples
    --------
    >>> x, y = np.linspace(0.0, 3.0, 4), np.linspace(0.0, 3.0, 4)
    >>> classes = np.ones((4, 4), dtype=int)
    >>> classes[2:, :] = 2  # the half x >= 2 m is weaker
    >>> soil_map = SoilClassMap(x, y, classes, {1: "lunar-simulant", "2": {"preset": "lunar-simulant",
    ...                                                                   "cohesion": 800.0}})
    >>> soil_map.soil_at(np.array([[0.4, 2.6]]), np.zeros((1, 2))).cohesion.tolist()
    [[8000.0, 800.0]]
    """

    def __init__(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        classes: npt.ArrayLike,
        table: Mapping[Any, Any],
        source: str = "soil classes given as arrays",
    ) -> None:
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        raw = np.asarray(classes)
        self.source = source
        problems = grid_problems(self.x, self.y, np.zeros(raw.shape))
        if raw.dtype.kind == "f":
            if not np.all(np.isfinite(raw)):
                problems.append("soil classes hold NaN (cells without a class)")
            elif not np.all(raw == np.round(raw)):
                problems.append("soil classes must be whole numbers")
        elif raw.dtype.kind not in "iu":
            problems.append(f"soil classes must be integers, got dtype {raw.dtype}")
        soils: dict[int, Soil] = {}
        for key, spec in table.items():
            try:
                number = int(key)
            except (TypeError, ValueError):
                problems.append(f"soil class {key!r}: must be a whole number")
                continue
            try:
                soils[number] = get_soil(spec)
            except UserInputError as exc:
                problems.append(f"soil class {number}: {exc}")
        if not problems:
            present = sorted(int(c) for c in np.unique(raw))
            missing = [c for c in present if c not in soils]
            if missing:
                problems.append(
                    f"classes {missing} occur in the map but have no soil; the table gives "
                    f"{sorted(soils) or 'none'}"
                )
            forms = {s.pressure_sinkage for s in soils.values()}
            if len(forms) > 1:
                problems.append(f"the classes' soils mix pressure-sinkage forms {sorted(forms)}: use one")
        if problems:
            raise TerrainError(f"{source}: " + "; ".join(problems))
        self.classes = raw.astype(np.int64)
        self.table = soils
        # Class numbers become rows of one lookup table per soil field: soil_at is then one gather.
        self._codes = np.array(sorted(soils), dtype=np.int64)
        self._rows = np.searchsorted(self._codes, self.classes)
        self._values = {
            name: np.array([float(getattr(soils[c], name)) for c in self._codes]) for name in NUMERIC_FIELDS
        }
        first = soils[int(self._codes[0])]
        self._pressure_sinkage = first.pressure_sinkage

    @property
    def codes(self) -> npt.NDArray[np.int64]:
        """The class numbers of the table, increasing: :meth:`rows_at` indexes them."""
        return self._codes

    @property
    def pressure_sinkage(self) -> str:
        """The pressure-sinkage form all classes share."""
        return str(self._pressure_sinkage)

    def rows_at(self, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.intp]:
        """Index into :attr:`codes` of the nearest cell's class at each point (a rover's per-step lookup)."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        return np.asarray(self._rows[_axis_index(self.x, xb), _axis_index(self.y, yb)])

    def class_at(self, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """The class of the nearest cell at each point."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        return np.asarray(self.classes[_axis_index(self.x, xb), _axis_index(self.y, yb)])

    def soil_at(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Soil:
        """One ``Soil`` whose numeric fields are arrays of the points' shape."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        rows = self._rows[_axis_index(self.x, xb), _axis_index(self.y, yb)]
        fields = {name: values[rows] for name, values in self._values.items()}
        return Soil(
            **fields, pressure_sinkage=self._pressure_sinkage, name="soil map", description=self.source
        )

    @classmethod
    def from_file(
        cls, path: str | Path, table: Mapping[Any, Any], variable: str = "soil_class"
    ) -> SoilClassMap:
        """Read a class raster from netCDF (coordinates ``x``, ``y`` in metres)."""
        path = Path(path)
        da = _read_raster(path, variable)
        units = da.attrs.get("units")
        if units not in (None, "1", ""):
            raise TerrainError(
                f"soil map {path}: variable {variable!r} has units {units!r}: classes have none"
            )
        return cls(da["x"].values, da["y"].values, da.values, table, source=str(path))


class SoilFieldMaps:
    """A base soil with some numeric fields given as rasters (bilinear between cell centres).

    Parameters
    ----------
    base : soil spec
        Preset name, soil table or ``Soil``: the fields without a raster.
    x, y : array_like
        Increasing uniform grid coordinates [m] shared by the rasters.
    fields : mapping from soil field name to array of shape (len(x), len(y))
        Values in the units of :func:`uqmob_terramechanics.soil.soil_fields`.

    Examples
    --------
    >>> x = y = np.linspace(0.0, 3.0, 4)
    >>> maps = SoilFieldMaps("lunar-simulant", x, y, {"cohesion": np.outer(x, np.ones(4)) * 1000.0})
    >>> maps.soil_at(np.array([1.5]), np.array([0.0])).cohesion.tolist()
    [1500.0]
    """

    def __init__(
        self,
        base: Any,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        fields: Mapping[str, npt.ArrayLike],
        source: str = "soil fields given as arrays",
    ) -> None:
        self.base = get_soil(base)
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        problems = []
        for name in fields:
            if name not in NUMERIC_FIELDS:
                problems.append(
                    f"{name!r} is not a soil field{did_you_mean(name, NUMERIC_FIELDS)}; "
                    f"allowed: {', '.join(NUMERIC_FIELDS)}"
                )
        arrays = {k: np.asarray(v, dtype=np.float64) for k, v in fields.items() if k in NUMERIC_FIELDS}
        for name, values in arrays.items():
            problems += [f"{name}: {p}" for p in grid_problems(self.x, self.y, values)]
        if problems:
            raise TerrainError(f"{source}: " + "; ".join(problems))
        self.source = source
        self._interpolants = {
            k: RegularGridInterpolator((self.x, self.y), v, method="linear") for k, v in arrays.items()
        }

    def soil_at(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Soil:
        """One ``Soil`` whose numeric fields are arrays of the points' shape (clamped to the map)."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        points = np.stack([np.clip(xb, self.x[0], self.x[-1]), np.clip(yb, self.y[0], self.y[-1])], axis=-1)
        values = {
            name: np.broadcast_to(np.asarray(getattr(self.base, name), dtype=np.float64), xb.shape).copy()
            for name in NUMERIC_FIELDS
        }
        for name, interpolant in self._interpolants.items():
            values[name] = interpolant(points)
        changes: dict[str, Any] = {**values, "name": "soil field maps", "description": self.source}
        return dataclasses.replace(self.base, **changes)

    @classmethod
    def from_file(
        cls, path: str | Path, base: Any, variables: Mapping[str, str] | None = None
    ) -> SoilFieldMaps:
        """Read rasters of soil fields from netCDF; ``variables`` maps soil field to variable name
        (default: every variable named after a soil field). Units must be the field's units."""
        path = Path(path)
        base_soil = get_soil(base)
        units = {f.name: f.units for f in soil_fields(base_soil.pressure_sinkage)}
        if variables is None:
            _check_file(path)
            with open_netcdf(path, "soil map") as ds:
                variables = {name: name for name in ds.data_vars if name in NUMERIC_FIELDS}
        arrays: dict[str, Array] = {}
        x = y = np.zeros(0)
        problems = []
        for name, var in variables.items():
            da = _read_raster(path, var)
            if name in units and da.attrs.get("units") != units[name]:
                problems.append(
                    f"variable {var!r} has units {da.attrs.get('units')!r}, {name} is in {units[name]!r}"
                )
            if arrays and (not np.array_equal(da["x"].values, x) or not np.array_equal(da["y"].values, y)):
                problems.append(f"variable {var!r} is not on the same x, y grid as the first soil field")
                continue
            x, y, arrays[name] = da["x"].values, da["y"].values, da.values
        if not arrays:
            problems.append(f"no soil field variables (allowed names: {', '.join(NUMERIC_FIELDS)})")
        if problems:
            raise TerrainError(f"soil map {path}: " + "; ".join(problems))
        return cls(base_soil, x, y, arrays, source=str(path))


def _check_file(path: Path) -> None:
    if not path.is_file():
        raise TerrainError(f"soil map {path}: not found")
    if path.suffix.lower() not in NETCDF_SUFFIXES:
        raise TerrainError(f"soil map {path}: must be netCDF ({', '.join(NETCDF_SUFFIXES)})")


def _read_raster(path: Path, variable: str) -> xr.DataArray:
    """A 2-D variable over ``x``, ``y`` in metres, transposed to ``(x, y)`` with increasing axes."""
    _check_file(path)
    da = read_netcdf_variable(path, variable, "soil map")
    if set(da.dims) != {"x", "y"} or any(n not in da.coords for n in ("x", "y")):
        raise TerrainError(
            f"soil map {path}: variable {variable!r} must be over coordinates x and y, has {da.dims}"
        )
    for name in ("x", "y"):
        if not is_metres(da[name].attrs.get("units")):
            raise TerrainError(
                f"soil map {path}: coordinate {name!r} has units {da[name].attrs.get('units')!r}, "
                "must be metres"
            )
    return xy_increasing(da)
