"""The local terrain frame and the height above ground reduce to the rovers' planar slope."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uqmob_numpy_rover.frames import Slope
from uqmob_terrain import HeightmapTerrain, PlaneTerrain
from uqmob_terrain.contact import height_above, local_frames


@pytest.mark.parametrize(("slope_deg", "heading_deg"), [(0.0, 0.0), (10.0, 0.0), (20.0, 35.0), (30.0, -90.0)])
def test_plane_frame_and_height_equal_the_slope(slope_deg: float, heading_deg: float) -> None:
    plane, slope = PlaneTerrain(slope_deg, heading_deg), Slope(slope_deg, heading_deg)
    frame = local_frames(plane.normal(0.0, 0.0), np.array([1.0, 0.0]))
    assert np.allclose(frame, slope.initial_attitude(), rtol=0, atol=1e-15)
    points = np.random.default_rng(0).uniform(-20, 20, (100, 4, 3))
    assert np.allclose(height_above(plane, points), slope.height_above(points), rtol=0, atol=1e-13)


def test_frames_are_rotations_and_follow_the_heading(data_dir: Path) -> None:
    terrain = HeightmapTerrain.from_file(data_dir / "crater.nc")
    rng = np.random.default_rng(1)
    x, y = rng.uniform(5, 25, (50, 4)), rng.uniform(-8, 8, (50, 4))
    yaw = rng.uniform(-np.pi, np.pi, (50, 4))
    frames = local_frames(terrain.normal(x, y), np.stack([np.cos(yaw), np.sin(yaw)], axis=-1))
    eye = np.broadcast_to(np.eye(3), frames.shape)
    assert np.allclose(np.swapaxes(frames, -1, -2) @ frames, eye, atol=1e-12)
    assert np.allclose(np.linalg.det(frames), 1.0)
    forward = frames[..., :, 0]
    assert np.allclose(np.arctan2(forward[..., 1], forward[..., 0]), yaw, atol=1e-12)


def test_height_above_a_curved_surface(data_dir: Path) -> None:
    """A point set d along the normal from the crater wall is d above it, to O(d^2 curvature)."""
    terrain = HeightmapTerrain.from_file(data_dir / "crater.nc")
    x, y = np.linspace(9.0, 21.0, 25), np.full(25, -5.0)
    h, n = terrain.height_and_normal(x, y)
    d = 0.055
    points = np.stack([x, y, h], axis=-1) + d * n
    assert np.abs(height_above(terrain, points) - d).max() < 2e-4
