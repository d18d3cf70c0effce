"""A bad terrain in a study: one clear message through ``uqmob validate`` and ``uqmob run`` (exit 2)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from uqmob.cli import main

FLAT = Path(__file__).parents[2] / "studies" / "data" / "terrain" / "flat.nc"


def study(folder: Path, terrain: str, start: str = "{x = 0.0, y = 0.0}") -> Path:
    path = folder / "study.toml"
    path.write_text(
        f"""
[study]
name = "terrain-check"
backend = "numpy-rover"
seed = 1
[scenario]
terrain = {terrain}
start = {start}
duration_s = 1.0
[parameters.cohesion]
distribution = "normal"
mean = 8000.0
std = 100.0
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 4
"""
    )
    return path


def validate(path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    assert main(["validate", str(path)]) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    return captured.err + captured.out


def _lonlat_geotiff(path: Path) -> Path:
    import rioxarray  # noqa: F401

    x, y = np.linspace(10.0, 10.01, 8), np.linspace(45.01, 45.0, 8)
    da = xr.DataArray(np.zeros((8, 8)), dims=("y", "x"), coords={"x": x, "y": y}).rio.write_crs("EPSG:4326")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rioxarray/affine deprecation chatter
        da.rio.to_raster(path)
    return path


def test_a_start_off_the_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = validate(
        study(tmp_path, f'{{type = "heightmap", file = "{FLAT}"}}', "{x = 50.0, y = 0.0}"), capsys
    )
    assert "[scenario].start" in text and "the start point is off the map" in text and "x [-5, 35] m" in text


def test_a_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = validate(
        study(tmp_path, f'{{type = "heightmap", file = "{FLAT}", variable = "elevaton"}}'), capsys
    )
    assert "no variable 'elevaton' (did you mean 'elevation'?)" in text
    missing = validate(study(tmp_path, f'{{type = "heightmap", file = "{tmp_path / "nowhere.nc"}"}}'), capsys)
    assert "nowhere.nc: not found" in missing


def test_a_geographic_crs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tif = _lonlat_geotiff(tmp_path / "lonlat.tif")
    text = validate(
        study(tmp_path, f'{{type = "heightmap", file = "{tif}"}}', "{x = 10.005, y = 45.005}"), capsys
    )
    assert "geographic CRS EPSG:4326" in text and "reproject the map to a projected CRS in metres" in text


@pytest.mark.slow  # a subprocess: imports and registries, 4 s on a quiet machine
def test_uqmob_run_stops_with_the_same_message(tmp_path: Path) -> None:
    path = study(tmp_path, f'{{type = "heightmap", file = "{FLAT}"}}', "{x = 50.0, y = 0.0}")
    done = subprocess.run(
        [sys.executable, "-m", "uqmob", "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 2
    assert "the start point is off the map" in done.stderr and "Traceback" not in done.stderr
