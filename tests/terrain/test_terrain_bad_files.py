"""Every bad heightmap gives one TerrainError naming the file and what is wrong."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from uqmob.errors import UserInputError
from uqmob_terrain import HeightmapTerrain, TerrainError

X = np.linspace(0.0, 10.0, 21)
Y = np.linspace(-2.0, 2.0, 9)


def dataset(
    z: np.ndarray | None = None,
    x: np.ndarray = X,
    y: np.ndarray = Y,
    units: str = "m",
    xy_units: str = "m",
    name: str = "elevation",
) -> xr.Dataset:
    z = np.zeros((y.size, x.size)) if z is None else z
    return xr.Dataset(
        {name: (("y", "x"), z, {"units": units})},
        coords={"x": ("x", x, {"units": xy_units}), "y": ("y", y, {"units": xy_units})},
    )


def write(ds: xr.Dataset, path: Path) -> Path:
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def message(path: Path, **kwargs: object) -> str:
    with pytest.raises(TerrainError) as info:
        HeightmapTerrain.from_file(path, **kwargs)  # type: ignore[arg-type]
    assert isinstance(info.value, UserInputError)
    text = str(info.value)
    assert str(path) in text and "\n" not in text  # one line, naming the file
    return text


def test_missing_variable(tmp_path: Path) -> None:
    path = write(dataset(name="height"), tmp_path / "dem.nc")
    text = message(path, variable="elevation")
    assert "no variable 'elevation'" in text and "variables in the file: height" in text


def test_nan_in_the_area_driven(tmp_path: Path) -> None:
    z = np.zeros((Y.size, X.size))
    z[4, 3] = np.nan  # y = 0, x = 1.5
    path = write(dataset(z), tmp_path / "holes.nc")
    text = message(path)
    assert "1 NaN (missing) heights" in text and "x = 1.5 m, y = 0 m" in text
    text = message(path, area=(0.0, 3.0, -1.0, 1.0))
    assert "in the area driven (x [0, 3], y [-1, 1] m, with 2 cells of margin)" in text
    # A hole away from the area driven is no problem: the map is cropped to the area.
    terrain = HeightmapTerrain.from_file(path, area=(6.0, 9.0, -1.0, 1.0))
    assert terrain.height(7.0, 0.0) == 0.0


def test_area_outside_the_map(tmp_path: Path) -> None:
    path = write(dataset(), tmp_path / "dem.nc")
    assert "is not inside the map" in message(path, area=(5.0, 20.0, -1.0, 1.0))


def test_non_uniform_grid(tmp_path: Path) -> None:
    x = np.concatenate([np.linspace(0.0, 5.0, 11), np.linspace(6.0, 10.0, 5)])
    path = write(dataset(np.zeros((Y.size, x.size)), x=x), tmp_path / "stretched.nc")
    assert "x is not uniformly spaced (cells from 0.5 to 1 m)" in message(path)


@pytest.mark.parametrize(
    ("units", "xy_units", "expected"),
    [
        ("ft", "m", "variable 'elevation' has units 'ft', must be metres"),
        ("m", "degrees_east", "coordinate 'x' has units 'degrees_east', must be metres"),
        ("", "m", "variable 'elevation' has units '', must be metres"),
    ],
)
def test_wrong_units(tmp_path: Path, units: str, xy_units: str, expected: str) -> None:
    path = write(dataset(units=units, xy_units=xy_units), tmp_path / "units.nc")
    assert expected in message(path)


def test_unknown_format_and_missing_file(tmp_path: Path) -> None:
    (tmp_path / "dem.csv").write_text("x,y,z\n")
    assert "unknown format '.csv'" in message(tmp_path / "dem.csv")
    assert "not found" in message(tmp_path / "nowhere.nc")


def _geotiff(path: Path, crs: str | None) -> Path:
    import rioxarray  # noqa: F401

    da = xr.DataArray(np.zeros((Y.size, X.size)), dims=("y", "x"), coords={"x": X, "y": Y[::-1]})
    if crs is not None:
        da = da.rio.write_crs(crs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rioxarray/affine deprecation chatter, and "no CRS" notices
        da.rio.to_raster(path)
    return path


def test_geographic_crs_is_refused(tmp_path: Path) -> None:
    text = message(_geotiff(tmp_path / "lonlat.tif", "EPSG:4326"))
    assert "geographic CRS EPSG:4326" in text and "reproject the map to a projected CRS in metres" in text


def test_geotiff_without_crs_is_refused(tmp_path: Path) -> None:
    assert "has no CRS" in message(_geotiff(tmp_path / "nocrs.tif", None))


def test_projected_crs_in_feet_is_refused(tmp_path: Path) -> None:
    text = message(_geotiff(tmp_path / "feet.tif", "EPSG:2227"))  # California zone 3, US survey feet
    assert "linear units" in text and "a projected CRS in metres is needed" in text


def test_utm_geotiff_reads(tmp_path: Path) -> None:
    terrain = HeightmapTerrain.from_file(_geotiff(tmp_path / "utm.tif", "EPSG:32633"))
    assert terrain.bounds == (0.0, 10.0, -2.0, 2.0)
