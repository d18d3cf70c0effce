"""Write the synthetic terrains and soil map of studies/data/terrain/ (run from the repository root).

Usage: ``python studies/data/make_terrains.py [out_dir]`` (default ``studies/data/terrain``).
Deterministic: the same files every run. See studies/data/README.md for what each file holds.

Grid of every heightmap: x from -5 to 35 m, y from -10 to 10 m, 0.25 m cells (161 x 81 points),
stored as float64 so the tilted plane is exact to round-off; the soil map has 0.5 m cells.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import xarray as xr

X = np.linspace(-5.0, 35.0, 161)
Y = np.linspace(-10.0, 10.0, 81)
SLOPE_DEG = 10.0
CRATER_CENTRE = (15.0, 0.0)  # m
CRATER_RIM_RADIUS = 7.0  # m
#: Mars equirectangular (sphere of the IAU Mars radius), the projection HiRISE DTMs come in.
MARS_EQC = "+proj=eqc +lat_ts=0 +lat_0=0 +lon_0=0 +x_0=0 +y_0=0 +R=3396190 +units=m +no_defs"


def tilted_plane(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The rovers' 10 deg slope at heading 0: rising toward +y, z = tan(10 deg) y."""
    return np.tan(np.deg2rad(SLOPE_DEG)) * y[None, :] + 0.0 * x[:, None]


def crater(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A bowl 1 m deep inside a 0.4 m raised rim of radius 7 m, with 2 cm of gentle roughness.

    Smooth (C-infinity): a super-Gaussian bowl plus a Gaussian ring; the inner wall is steepest,
    about 26 deg, 5.3 m from the centre; heights run from -1.02 to 0.36 m.
    """
    r = np.hypot(x[:, None] - CRATER_CENTRE[0], y[None, :] - CRATER_CENTRE[1])
    bowl = -1.0 * np.exp(-((r / (0.8 * CRATER_RIM_RADIUS)) ** 4))
    rim = 0.4 * np.exp(-(((r - CRATER_RIM_RADIUS) / 2.0) ** 2))
    rough = 0.02 * np.sin(2 * np.pi * x[:, None] / 3.1) * np.cos(2 * np.pi * y[None, :] / 2.3)
    return bowl + rim + rough


def dunes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Transverse ripples across x: 8 m wavelength, 0.25 m amplitude, crests sinuous along y.

    The second harmonic makes the faces asymmetric (steeper toward +x, the lee side); the
    steepest face is about 17 deg.
    """
    phase = 2 * np.pi * x[:, None] / 8.0 + 0.6 * np.sin(2 * np.pi * y[None, :] / 15.0)
    return 0.25 * (np.sin(phase) + 0.25 * np.sin(2 * phase))


def heightmap(z: np.ndarray, title: str) -> xr.Dataset:
    ds = xr.Dataset(
        {"elevation": (("y", "x"), z.T, {"units": "m", "long_name": "ground height above the datum"})},
        coords={
            "x": ("x", X, {"units": "m", "long_name": "easting in the map frame"}),
            "y": ("y", Y, {"units": "m", "long_name": "northing in the map frame"}),
        },
        attrs={"title": title, "source": "synthetic, studies/data/make_terrains.py"},
    )
    return ds


def soil_classes() -> xr.Dataset:
    """Class 1 (strong soil) everywhere but a weaker patch, class 2, on the crater's south inner wall."""
    xs, ys = np.linspace(-5.0, 35.0, 81), np.linspace(-10.0, 10.0, 41)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    patch = ((gx - 15.0) / 3.0) ** 2 + ((gy + 5.0) / 2.0) ** 2 <= 1.0
    classes = np.where(patch, 2, 1).astype(np.int8)
    return xr.Dataset(
        {
            "soil_class": (
                ("y", "x"),
                classes.T,
                {
                    "units": "1",
                    "long_name": "soil class",
                    "flag_values": np.array([1, 2], dtype=np.int8),
                    "flag_meanings": "strong_soil weak_patch",
                },
            )
        },
        coords={"x": ("x", xs, {"units": "m"}), "y": ("y", ys, {"units": "m"})},
        attrs={
            "title": "soil classes for crater.nc: a weak elliptic patch (3 m x 2 m semi-axes) at (15, -5) m",
            "source": "synthetic, studies/data/make_terrains.py",
        },
    )


def write_netcdf(ds: xr.Dataset, path: Path) -> None:
    encoding = {name: {"zlib": True, "complevel": 4} for name in ds.data_vars}
    ds.to_netcdf(path, engine="h5netcdf", encoding=encoding)


def write_geotiff(z: np.ndarray, path: Path) -> None:
    import rioxarray  # noqa: F401  (registers the .rio accessor)

    da = xr.DataArray(z.T[::-1], dims=("y", "x"), coords={"x": X, "y": Y[::-1]})  # rows north to south
    da.attrs["units"] = "m"
    da = da.rio.write_crs(MARS_EQC).rio.write_nodata(np.nan)
    da.rio.to_raster(path, compress="deflate")


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_netcdf(
        heightmap(tilted_plane(X, Y), "tilted plane, 10 deg, rising toward +y"), out / "tilted-plane-10deg.nc"
    )
    write_netcdf(heightmap(0.0 * tilted_plane(X, Y), "flat ground at z = 0"), out / "flat.nc")
    write_netcdf(heightmap(crater(X, Y), "crater of 7 m rim radius centred at (15, 0) m"), out / "crater.nc")
    write_netcdf(heightmap(dunes(X, Y), "transverse dunes of 8 m wavelength across x"), out / "dunes.nc")
    write_geotiff(crater(X, Y), out / "crater.tif")
    write_netcdf(soil_classes(), out / "crater-soil.nc")
    for path in sorted(out.iterdir()):
        print(f"{path}: {path.stat().st_size / 1024:.0f} kB")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent / "terrain")
