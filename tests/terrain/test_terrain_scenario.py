"""The scenario's terrain, start and soil_map tables: objects, or every problem at once."""

from __future__ import annotations

from pathlib import Path

import pytest

from uqmob_terrain import HeightmapTerrain, PlaneTerrain, SoilClassMap, StartPose
from uqmob_terrain.scenario import parse_soil_map, parse_start, parse_terrain


def test_plane_shorthand_and_table() -> None:
    assert parse_terrain(None, slope_deg=10.0, heading_deg=5.0) == (PlaneTerrain(10.0, 5.0), [])
    assert parse_terrain({"type": "plane"}, slope_deg=10.0) == (PlaneTerrain(10.0, 0.0), [])
    terrain, problems = parse_terrain({"type": "plane", "slope_deg": 60, "heading_deg": "up", "tilt": 1})
    assert terrain is None and len(problems) == 3
    assert "scenario terrain.slope_deg = 60: must be a number in [0, 45]" in problems
    assert "scenario terrain.heading_deg = 'up': must be a finite number" in problems


def test_heightmap_relative_to_the_study(data_dir: Path) -> None:
    spec = {"type": "heightmap", "file": "terrain/crater.nc", "variable": "elevation"}
    terrain, problems = parse_terrain(spec, base_dir=data_dir.parent)
    assert problems == [] and isinstance(terrain, HeightmapTerrain)
    _, problems = parse_terrain({**spec, "variable": "elevaton"}, base_dir=data_dir.parent)
    assert len(problems) == 1
    assert problems[0].startswith("scenario terrain.file = 'terrain/crater.nc': terrain file ")
    assert "no variable 'elevaton' (did you mean 'elevation'?)" in problems[0]
    _, problems = parse_terrain({"type": "heightmap", "file": "x.nc", "interpolation": "bilinear"})
    assert problems == [
        "scenario terrain.interpolation = 'bilinear': must be one of cubic-convolution, spline"
    ]
    _, problems = parse_terrain({"type": "dem"})
    assert problems == ["scenario terrain.type = 'dem': must be one of plane, heightmap"]


def test_start_pose(data_dir: Path) -> None:
    assert parse_start(None) == (StartPose(), [])
    terrain = HeightmapTerrain.from_file(data_dir / "flat.nc")
    assert parse_start({"x": 1.0, "y": -2.0, "heading_deg": 45}, terrain) == (StartPose(1.0, -2.0, 45.0), [])
    pose, problems = parse_start({"x": 100.0}, terrain)
    assert pose is None and "the start point is off the map" in problems[0]
    _, problems = parse_start({"x": True, "z": 0.0})
    assert len(problems) == 2


def test_soil_map_table(data_dir: Path) -> None:
    spec = {"file": "crater-soil.nc", "classes": {"1": "lunar-simulant", "2": "toyoura-sand"}}
    soil_map, problems = parse_soil_map(spec, base_dir=data_dir)
    assert problems == [] and isinstance(soil_map, SoilClassMap)
    _, problems = parse_soil_map({"file": "crater-soil.nc", "classes": {"1": "lunar-simulant"}}, data_dir)
    assert "classes [2] occur in the map but have no soil" in problems[0]
    assert parse_soil_map(None) == (None, [])


@pytest.mark.parametrize("spec", [[1, 2], "crater.nc"])
def test_soil_map_not_a_table(spec: object) -> None:
    assert "must be a table" in parse_soil_map(spec)[1][0]  # type: ignore[arg-type]
