"""Terrain for the rover backends: planes, heightmaps (netCDF, GeoTIFF) and soil maps.

Shared by ``numpy-rover`` and ``bullet-rover``; see docs/terrain.md. The objects answer for points
of any shape (samples x wheels), in the world frame of :mod:`uqmob_numpy_rover.frames`.
"""

from uqmob_terrain.contact import height_above, local_frames
from uqmob_terrain.heightmap import HeightmapTerrain
from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain, TerrainError, normal_from_gradient
from uqmob_terrain.scenario import StartPose, parse_soil_map, parse_start, parse_terrain
from uqmob_terrain.soil_map import SoilClassMap, SoilFieldMaps

__all__ = [
    "HeightmapTerrain",
    "PlaneTerrain",
    "SoilClassMap",
    "SoilFieldMaps",
    "StartPose",
    "Terrain",
    "TerrainError",
    "height_above",
    "local_frames",
    "normal_from_gradient",
    "parse_soil_map",
    "parse_start",
    "parse_terrain",
]
