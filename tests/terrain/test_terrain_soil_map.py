"""Soil maps: a single class is the uniform soil exactly; lookups are nearest-class or bilinear."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from uqmob_terrain import SoilClassMap, SoilFieldMaps, TerrainError
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.soil import NUMERIC_FIELDS, get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL

X = np.linspace(0.0, 10.0, 21)
Y = np.linspace(-2.0, 2.0, 9)


@pytest.mark.parametrize("preset", ["lunar-simulant", "toyoura-sand"])
def test_one_class_equals_the_uniform_soil_exactly(preset: str) -> None:
    soil_map = SoilClassMap(X, Y, np.full((X.size, Y.size), 3), {"3": preset})
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1, 11, (50, 4)), rng.uniform(-3, 3, (50, 4))  # some beyond the map
    mapped, uniform = soil_map.soil_at(x, y), get_soil(preset)
    for name in NUMERIC_FIELDS:
        assert np.array_equal(getattr(mapped, name), np.full((50, 4), getattr(uniform, name)))
    assert mapped.pressure_sinkage == uniform.pressure_sinkage
    # And the wheel-soil model sees no difference, to the last bit.
    state = WheelState(
        rng.uniform(0, 0.01, (50, 4)), rng.uniform(0, 0.6, (50, 4)), rng.uniform(-0.3, 0.3, (50, 4))
    )
    model = IshigamiWheelModel()
    from_map, from_uniform = (
        model.forces(state, mapped, PAPER_WHEEL),
        model.forces(state, uniform, PAPER_WHEEL),
    )
    for part in dataclasses.fields(from_map):
        assert np.array_equal(getattr(from_map, part.name), getattr(from_uniform, part.name)), part.name


def test_nearest_class_lookup() -> None:
    classes = np.ones((X.size, Y.size), dtype=int)
    classes[X >= 5.0, :] = 2  # cells centred at x >= 5 m are weak
    soil_map = SoilClassMap(X, Y, classes, {1: "lunar-simulant", 2: "toyoura-sand"})
    x = np.array([4.0, 4.74, 4.76, 9.0, 50.0])  # the boundary is half-way between 4.5 and 5.0
    assert soil_map.class_at(x, 0.0).tolist() == [1, 1, 2, 2, 2]
    cohesion = soil_map.soil_at(x, np.zeros(5)).cohesion
    assert cohesion.tolist() == [8000.0, 8000.0, 80.0, 80.0, 80.0]


def test_shipped_crater_soil_map_has_its_weak_patch(data_dir: Path) -> None:
    soil_map = SoilClassMap.from_file(data_dir / "crater-soil.nc", {1: "lunar-simulant", 2: "toyoura-sand"})
    # The patch: an ellipse of semi-axes 3 m (x) and 2 m (y) centred at (15, -5) m.
    assert soil_map.class_at(
        np.array([15.0, 17.5, 15.0, 19.0, 15.0]), np.array([-5.0, -5.0, -3.5, -5.0, 0.0])
    ).tolist() == [2, 2, 2, 1, 1]
    assert np.count_nonzero(soil_map.classes == 2) == pytest.approx(np.pi * 3 * 2 / 0.25, rel=0.1)


def test_class_map_problems_are_listed_at_once() -> None:
    classes = np.ones((X.size, Y.size), dtype=int)
    classes[0, 0] = 7
    with pytest.raises(TerrainError) as info:
        SoilClassMap(X, Y, classes, {1: "lunar-simulant", "two": "toyoura-sand", 3: "mud"}, source="map.nc")
    text = str(info.value)
    assert text.startswith("map.nc: ")
    assert "soil class 'two': must be a whole number" in text
    assert "soil class 3: unknown soil preset 'mud'" in text
    with pytest.raises(TerrainError, match=r"classes \[7\] occur in the map but have no soil"):
        SoilClassMap(X, Y, classes, {1: "lunar-simulant"})
    bekker = {"preset": "lunar-simulant", "pressure_sinkage": "bekker"}
    with pytest.raises(TerrainError, match="mix pressure-sinkage forms"):
        SoilClassMap(X, Y, np.where(classes == 7, 2, 1), {1: "lunar-simulant", 2: bekker})


def test_field_maps_are_bilinear_and_keep_the_base_soil() -> None:
    cohesion = 1000.0 + 100.0 * X[:, None] + 50.0 * Y[None, :]  # bilinear interpolation is exact
    maps = SoilFieldMaps("lunar-simulant", X, Y, {"cohesion": cohesion})
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 10, (20, 4)), rng.uniform(-2, 2, (20, 4))
    soil = maps.soil_at(x, y)
    assert np.allclose(soil.cohesion, 1000.0 + 100.0 * x + 50.0 * y, rtol=1e-13)
    assert np.array_equal(soil.friction_angle, np.full((20, 4), 37.2))
    with pytest.raises(TerrainError, match="'cohesoin' is not a soil field \\(did you mean 'cohesion'\\?\\)"):
        SoilFieldMaps("lunar-simulant", X, Y, {"cohesoin": cohesion})


def test_field_maps_from_file_check_units(tmp_path: Path) -> None:
    values = 1000.0 + 100.0 * X[None, :] + 0.0 * Y[:, None]
    coords = {"x": ("x", X, {"units": "m"}), "y": ("y", Y, {"units": "m"})}
    good = xr.Dataset({"cohesion": (("y", "x"), values, {"units": "Pa"})}, coords=coords)
    good.to_netcdf(tmp_path / "good.nc", engine="h5netcdf")
    maps = SoilFieldMaps.from_file(tmp_path / "good.nc", "lunar-simulant")
    assert maps.soil_at(np.array([2.5]), np.array([0.0])).cohesion.tolist() == [1250.0]
    bad = good.assign(cohesion=good.cohesion.assign_attrs(units="kPa"))
    bad.to_netcdf(tmp_path / "bad.nc", engine="h5netcdf")
    with pytest.raises(TerrainError, match="variable 'cohesion' has units 'kPa', cohesion is in 'Pa'"):
        SoilFieldMaps.from_file(tmp_path / "bad.nc", "lunar-simulant")
    assert dataclasses.is_dataclass(maps.base)


def test_soil_and_elevation_maps_read_metres_and_files_alike(tmp_path: Path) -> None:
    """The soil map accepts coordinate units the elevation map accepts (' Metres', case and spaces
    aside), flips a decreasing axis the same way, and a file that is not netCDF is one TerrainError."""
    from uqmob_terrain.heightmap import read_elevation

    values = 1000.0 + 100.0 * X[None, :] + 10.0 * Y[:, None]
    coords = {"x": ("x", X, {"units": " Metres"}), "y": ("y", Y[::-1], {"units": "m "})}
    ds = xr.Dataset(
        {
            "cohesion": (("y", "x"), values[::-1], {"units": "Pa"}),
            "elevation": (("y", "x"), values[::-1] / 1000.0, {"units": "m"}),
        },
        coords=coords,
    )
    ds.to_netcdf(tmp_path / "map.nc", engine="h5netcdf")
    maps = SoilFieldMaps.from_file(tmp_path / "map.nc", "lunar-simulant")
    # bilinear is exact on this plane: 1000 + 100 x + 10 y at (2.5, 1.0)
    assert maps.soil_at(np.array([2.5]), np.array([1.0])).cohesion.tolist() == pytest.approx([1260.0])
    x, y, z = read_elevation(tmp_path / "map.nc")
    assert np.all(np.diff(y) > 0) and z[5, 8] == pytest.approx((1000.0 + 100.0 * x[5] + 10.0 * y[8]) / 1000.0)
    (tmp_path / "broken.nc").write_bytes(b"not a netCDF file")
    for read in (lambda p: SoilFieldMaps.from_file(p, "lunar-simulant"), read_elevation):
        with pytest.raises(TerrainError, match=r"broken\.nc: cannot be read as netCDF"):
            read(tmp_path / "broken.nc")
