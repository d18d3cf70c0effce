"""HeightmapTerrain: the shipped files, exactness on planes, convergence and C1 continuity."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from uqmob_terrain import HeightmapTerrain, PlaneTerrain, Terrain
from uqmob_terrain.interpolation import METHODS, GridInterpolant


def wavy(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A smooth test surface with curvature in both directions."""
    return np.sin(0.7 * x) * np.cos(0.4 * y) + 0.1 * x * y


def wavy_gradient(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    gx = 0.7 * np.cos(0.7 * x) * np.cos(0.4 * y) + 0.1 * y
    gy = -0.4 * np.sin(0.7 * x) * np.sin(0.4 * y) + 0.1 * x
    return np.stack([gx, gy], axis=-1)


@pytest.mark.parametrize("method", METHODS)
def test_tilted_plane_file_equals_plane_terrain(data_dir: Path, method: str) -> None:
    terrain = HeightmapTerrain.from_file(data_dir / "tilted-plane-10deg.nc", method=method)
    plane = PlaneTerrain(10.0, 0.0)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-5, 35, (500, 4)), rng.uniform(-10, 10, (500, 4))  # samples x wheels
    h, n = terrain.height_and_normal(x, y)
    assert h.shape == (500, 4) and n.shape == (500, 4, 3)
    assert np.abs(h - plane.height(x, y)).max() < 1e-9
    assert np.abs(n - plane.normal(x, y)).max() < 1e-9
    # The grid nodes and the map edges too.
    assert np.abs(terrain.height(35.0, 10.0) - plane.height(35.0, 10.0)) < 1e-9


def test_flat_file_equals_flat_plane(data_dir: Path) -> None:
    terrain = HeightmapTerrain.from_file(data_dir / "flat.nc")
    x, y = np.linspace(-5, 35, 77)[:, None], np.linspace(-10, 10, 13)[None, :]
    assert np.array_equal(terrain.height(x, y), np.zeros((77, 13)))
    assert np.array_equal(terrain.normal(x, y), PlaneTerrain(0.0).normal(x, y))


def test_geotiff_and_netcdf_crater_agree(data_dir: Path) -> None:
    nc = HeightmapTerrain.from_file(data_dir / "crater.nc")
    tif = HeightmapTerrain.from_file(data_dir / "crater.tif")
    assert isinstance(tif, Terrain)
    assert np.array_equal(nc.x, tif.x) and np.array_equal(nc.y, tif.y)
    assert np.array_equal(nc.elevation, tif.elevation)  # GeoTIFF rows (north first) are flipped back


@pytest.mark.parametrize(("method", "degree"), [("cubic-convolution", 2), ("spline", 3)])
def test_polynomials_reproduced_exactly(method: str, degree: int) -> None:
    """Keys' cubic convolution is exact for quadratics, the bicubic spline for cubics (edges included)."""
    x, y = np.linspace(-2.0, 3.0, 11), np.linspace(0.0, 2.0, 9)

    def poly(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return 1.0 + 0.5 * a - b + 0.3 * a * b + 0.2 * a**2 - 0.1 * b**2 + (0.05 * a**3 * (degree == 3))

    interp = GridInterpolant(x, y, poly(x[:, None], y[None, :]), method)  # type: ignore[arg-type]
    rng = np.random.default_rng(1)
    px, py = rng.uniform(-2.0, 3.0, 300), rng.uniform(0.0, 2.0, 300)
    h, _ = interp.evaluate(px, py)
    assert np.abs(h - poly(px, py)).max() < 1e-12


@pytest.mark.parametrize(("method", "min_ratio"), [("cubic-convolution", 6.0), ("spline", 12.0)])
def test_error_converges_at_the_interpolants_order(method: str, min_ratio: float) -> None:
    """Halving the cell divides the height error by ~8 (third order) or ~16 (fourth order)."""
    rng = np.random.default_rng(2)
    px, py = rng.uniform(0.5, 9.5, 2000), rng.uniform(0.5, 9.5, 2000)
    errors = []
    for n in (41, 81):
        x = y = np.linspace(0.0, 10.0, n)
        terrain = HeightmapTerrain(x, y, wavy(x[:, None], y[None, :]), method=method)  # type: ignore[arg-type]
        errors.append(np.abs(terrain.height(px, py) - wavy(px, py)).max())
    assert errors[0] / errors[1] > min_ratio
    # And the gradient is a consistent approximation of the true slope.
    assert np.abs(terrain.gradient(px, py) - wavy_gradient(px, py)).max() < 1e-3


def _jump_across_edges(gradient_left: np.ndarray, gradient_right: np.ndarray) -> float:
    return float(np.abs(gradient_left - gradient_right).max())


@pytest.mark.parametrize("method", METHODS)
def test_normals_are_continuous_across_cell_edges_unlike_bilinear(method: str) -> None:
    x = np.linspace(0.0, 10.0, 21)  # 0.5 m cells
    y = np.linspace(0.0, 5.0, 11)
    z = wavy(x[:, None], y[None, :])
    terrain = HeightmapTerrain(x, y, z, method=method)  # type: ignore[arg-type]
    edges = x[1:-1]  # interior cell edges across x
    py = np.full_like(edges, 2.3)
    eps = 1e-7
    left, right = terrain.normal(edges - eps, py), terrain.normal(edges + eps, py)
    assert _jump_across_edges(left, right) < 1e-5  # C1: jumps vanish with eps

    # Bilinear interpolation of the same grid: its slope is constant along x in each cell and
    # jumps at every edge by the change of the cell-to-cell difference, O(h z'') ~ 0.1 here.
    bilinear = RegularGridInterpolator((x, y), z, method="linear")
    h = 1e-4  # a one-sided difference stays inside one cell

    def bilinear_dzdx(px: np.ndarray, side: float) -> np.ndarray:
        a = np.stack([px, py], axis=-1)
        b = np.stack([px + side * h, py], axis=-1)
        return side * (bilinear(b) - bilinear(a)) / h

    jump = np.abs(bilinear_dzdx(edges, 1.0) - bilinear_dzdx(edges, -1.0)).max()
    assert jump > 0.05


def test_inside_marks_the_map_and_shapes_follow_the_points(data_dir: Path) -> None:
    terrain = HeightmapTerrain.from_file(data_dir / "crater.nc")
    assert terrain.bounds == (-5.0, 35.0, -10.0, 10.0)
    inside = terrain.inside(
        np.array([[0.0, -5.0, 35.01], [10.0, 40.0, 0.0]]), np.array([[0.0, 10.0, 0.0], [-10.5, 0.0, 0.0]])
    )
    assert inside.tolist() == [[True, True, False], [False, False, True]]
    assert terrain.gradient(np.zeros((2, 3, 4)), 0.0).shape == (2, 3, 4, 2)
    # The crater's centre is its lowest point and level there (symmetric bowl, roughness aside).
    assert terrain.height(15.0, 0.0) < terrain.height(15.0, 7.0)
    assert abs(terrain.gradient(15.0, 0.0)[1]) < 0.05


def test_area_crops_the_map(data_dir: Path) -> None:
    full = HeightmapTerrain.from_file(data_dir / "dunes.nc")
    part = HeightmapTerrain.from_file(data_dir / "dunes.nc", area=(0.0, 10.0, -2.0, 2.0))
    assert part.bounds == (-0.5, 10.5, -2.5, 2.5)  # two cells of margin
    p = np.array([1.1, 5.3, 9.9]), np.array([-1.9, 0.2, 1.7])
    assert np.allclose(part.height(*p), full.height(*p), rtol=0, atol=1e-12)
