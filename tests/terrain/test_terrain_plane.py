"""PlaneTerrain is the rovers' planar slope (uqmob_numpy_rover.frames.Slope) in the Terrain protocol."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob_numpy_rover.frames import Slope
from uqmob_terrain import PlaneTerrain, Terrain, normal_from_gradient

CASES = [(0.0, 0.0), (10.0, 0.0), (10.0, 30.0), (25.0, -120.0), (45.0, 90.0)]


@pytest.mark.parametrize(("slope_deg", "heading_deg"), CASES)
def test_normal_is_the_slope_normal_bit_for_bit(slope_deg: float, heading_deg: float) -> None:
    plane, slope = PlaneTerrain(slope_deg, heading_deg), Slope(slope_deg, heading_deg)
    normals = plane.normal(np.zeros((3, 4)), np.ones((3, 4)))
    assert normals.shape == (3, 4, 3)
    assert np.array_equal(normals, np.broadcast_to(slope.normal, (3, 4, 3)))
    # The rover's initial body z axis is that normal too.
    assert np.allclose(slope.initial_attitude()[:, 2], plane.unit_normal, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("slope_deg", "heading_deg"), CASES)
def test_surface_points_lie_on_the_slope(slope_deg: float, heading_deg: float) -> None:
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-50, 50, (200, 4)), rng.uniform(-50, 50, (200, 4))
    plane, slope = PlaneTerrain(slope_deg, heading_deg), Slope(slope_deg, heading_deg)
    points = np.stack([x, y, plane.height(x, y)], axis=-1)
    # Slope.height_above is the distance along the normal: zero on the surface.
    assert np.abs(slope.height_above(points)).max() < 1e-13
    # A point 1 m straight up is cos(slope) above the plane along its normal.
    up = points + np.array([0.0, 0.0, 1.0])
    assert np.allclose(slope.height_above(up), np.cos(np.deg2rad(slope_deg)), rtol=0, atol=1e-13)


def test_gradient_and_normal_agree_and_shapes() -> None:
    plane = PlaneTerrain(10.0, 30.0)
    x = np.zeros((5, 4))
    assert isinstance(plane, Terrain)
    assert plane.gradient(x, x).shape == (5, 4, 2)
    assert np.allclose(normal_from_gradient(plane.gradient(x, x)), plane.normal(x, x), rtol=0, atol=1e-15)
    assert plane.inside(x, x).all()
    # Heading 0: the plane rises toward +y at tan(10 deg) and is level along x (the contour line).
    flat = PlaneTerrain(10.0, 0.0)
    assert flat.height(7.0, 0.0) == 0.0
    assert flat.height(0.0, 2.0) == pytest.approx(2.0 * np.tan(np.deg2rad(10.0)), rel=1e-15)
