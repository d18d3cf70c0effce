"""The scenario's ``terrain``, ``start`` and ``soil_map`` tables, checked and turned into objects.

For the rover backends' scenario code (:mod:`uqmob_numpy_rover.scenario`, see docs/terrain.md)::

    terrain = {type = "plane", slope_deg = 10, heading_deg = 0}
    terrain = {type = "heightmap", file = "data/terrain/crater.nc", variable = "elevation",
               interpolation = "cubic-convolution"}
    start = {x = 0.0, y = 0.0, heading_deg = 0.0}
    soil_map = {file = "data/terrain/crater-soil.nc", variable = "soil_class",
                classes = {1 = "lunar-simulant", 2 = "toyoura-sand"}}

Each ``parse_*`` function returns the object (None if the table is invalid) and the list of every
problem found, each a line naming the key, the value and what is allowed, so the caller can gather
them with its own into one :class:`~uqmob.errors.ScenarioError`. Relative file names are taken
relative to ``base_dir`` (the study file's folder).

Parsing a map file is slow next to a rover step, and a scenario is parsed many times (parameters,
output template, every batch): the parsed terrain and soil map are kept per file (resolved path,
modification time and size) and options, so an edited file is read again. A table may carry a
``sha256`` of its file's content (:func:`file_digest`), which the rover backends add so that the
run cache keys runs on the file's content (a changed map never reuses runs); it is not checked here.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uqmob.contract import is_real_number
from uqmob.errors import UserInputError, did_you_mean
from uqmob_terrain.heightmap import HeightmapTerrain, check_method
from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain
from uqmob_terrain.soil_map import SoilClassMap

TERRAIN_TYPES = ("plane", "heightmap")
_KEYS = {
    "plane": ("type", "slope_deg", "heading_deg"),
    "heightmap": ("type", "file", "variable", "interpolation", "sha256"),
}
START_KEYS = ("x", "y", "heading_deg")
SOIL_MAP_KEYS = ("file", "variable", "classes", "sha256")
MAX_SLOPE_DEG = 45.0
#: Parsed maps kept per process (a few, each well under a megabyte for the shipped maps).
CACHE_SIZE = 16
_PARSED: dict[tuple[Any, ...], Any] = {}
_DIGESTS: dict[tuple[str, int, int], str] = {}


def _file_key(path: Path) -> tuple[str, int, int] | None:
    try:
        stat = path.stat()
    except OSError:
        return None
    return (str(path.resolve()), stat.st_mtime_ns, stat.st_size)


def file_digest(file: Any, base_dir: Path | None = None) -> str | None:
    """The SHA-256 of a map file's content (None if it cannot be read), kept per path, mtime and size.

    Examples
    --------
    >>> file_digest("no/such/file.nc") is None
    True
    """
    path = _resolve(file, base_dir)
    key = _file_key(path)
    if key is None:
        return None
    known = _DIGESTS.get(key)
    if known is None:
        try:
            known = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            return None
        _DIGESTS[key] = known
    return known


def _cached(key: tuple[Any, ...] | None, build: Any) -> Any:
    """``build()``, kept under ``key`` (None: not kept); a build that raises is not kept."""
    if key is None:
        return build()
    if key not in _PARSED:
        if len(_PARSED) >= CACHE_SIZE:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[key] = build()
    return _PARSED[key]


@dataclass(frozen=True)
class StartPose:
    """Where the rover starts on the map: position [m] and heading from world ``+x`` toward ``+y`` [deg]."""

    x: float = 0.0
    y: float = 0.0
    heading_deg: float = 0.0


def _unknown(where: str, table: Mapping[str, Any], allowed: Sequence[str]) -> list[str]:
    return [
        f"scenario {where}.{key} = {value!r}: unknown key{did_you_mean(str(key), allowed)}; "
        f"allowed: {', '.join(allowed)}"
        for key, value in table.items()
        if key not in allowed
    ]


def _number(
    where: str, table: Mapping[str, Any], key: str, default: float, low: float, high: float
) -> tuple[float, list[str]]:
    value = table.get(key, default)
    if is_real_number(value) and math.isfinite(value) and low <= float(value) <= high:
        return float(value), []
    allowed = "a finite number" if math.isinf(low) else f"a number in [{low:g}, {high:g}]"
    return math.nan, [f"scenario {where}.{key} = {value!r}: must be {allowed}"]


def _resolve(file: Any, base_dir: Path | None) -> Path:
    path = Path(str(file)).expanduser()
    return path if path.is_absolute() or base_dir is None else Path(base_dir) / path


def parse_terrain(
    spec: Mapping[str, Any] | None,
    base_dir: Path | None = None,
    slope_deg: float = 0.0,
    heading_deg: float = 0.0,
    area: Sequence[float] | None = None,
) -> tuple[Terrain | None, list[str]]:
    """The terrain of a scenario (``spec`` None: the plane of the ``slope_deg``/``heading_deg`` shorthand).

    Examples
    --------
    >>> terrain, problems = parse_terrain({"type": "plane", "slope_deg": 10.0})
    >>> terrain, problems
    (PlaneTerrain(slope_deg=10.0, heading_deg=0.0), [])
    >>> for line in parse_terrain({"type": "heightmap", "fiel": "dem.nc"})[1]:
    ...     print(line)  # doctest: +ELLIPSIS
    scenario terrain.fiel = 'dem.nc': unknown key (did you mean 'file'?); allowed: type, file, ...
    scenario terrain.file: missing (a heightmap needs the file of its heights)
    """
    if spec is None:
        return PlaneTerrain(slope_deg, heading_deg), []
    if not isinstance(spec, Mapping):
        return None, [f"scenario terrain = {spec!r}: must be a table with type = 'plane' or 'heightmap'"]
    kind = spec.get("type")
    if kind not in TERRAIN_TYPES:
        return None, [
            f"scenario terrain.type = {kind!r}: must be one of {', '.join(TERRAIN_TYPES)}"
            f"{did_you_mean(str(kind), TERRAIN_TYPES)}"
        ]
    problems = _unknown("terrain", spec, _KEYS[kind])
    if kind == "plane":
        slope, p1 = _number("terrain", spec, "slope_deg", slope_deg, 0.0, MAX_SLOPE_DEG)
        heading, p2 = _number("terrain", spec, "heading_deg", heading_deg, -math.inf, math.inf)
        problems += p1 + p2
        return (None if problems else PlaneTerrain(slope, heading)), problems
    variable = spec.get("variable", "elevation")
    method = spec.get("interpolation", "cubic-convolution")
    if not isinstance(variable, str):
        problems.append(f"scenario terrain.variable = {variable!r}: must be a variable name (a string)")
    bad_method = check_method(str(method))
    if bad_method:
        problems.append(f"scenario terrain.{bad_method}")
    if "file" not in spec:
        problems.append("scenario terrain.file: missing (a heightmap needs the file of its heights)")
    if problems:
        return None, problems
    path = _resolve(spec["file"], base_dir)
    file_key = _file_key(path)
    key = (
        None
        if file_key is None
        else ("heightmap", file_key, variable, method, None if area is None else tuple(area))
    )
    try:
        terrain = _cached(key, lambda: HeightmapTerrain.from_file(path, variable, area, method))
    except UserInputError as exc:
        return None, [f"scenario terrain.file = {spec['file']!r}: {exc}"]
    return terrain, []


def parse_start(
    spec: Mapping[str, Any] | None, terrain: Terrain | None = None
) -> tuple[StartPose | None, list[str]]:
    """The start pose (default the origin, heading +x); on a map it must be inside the map.

    Examples
    --------
    >>> parse_start({"x": 2.0, "heading_deg": 90.0})
    (StartPose(x=2.0, y=0.0, heading_deg=90.0), [])
    >>> parse_start({"x": "two"})[1]
    ["scenario start.x = 'two': must be a finite number"]
    """
    if spec is None:
        spec = {}
    if not isinstance(spec, Mapping):
        return None, [f"scenario start = {spec!r}: must be a table {{x = ..., y = ..., heading_deg = ...}}"]
    problems = _unknown("start", spec, START_KEYS)
    values = []
    for key in START_KEYS:
        value, p = _number("start", spec, key, 0.0, -math.inf, math.inf)
        values.append(value)
        problems += p
    if problems:
        return None, problems
    pose = StartPose(*values)
    if terrain is not None and not bool(terrain.inside(pose.x, pose.y)):
        return None, [f"scenario start = {dict(spec)!r}: the start point is off the map ({terrain!r})"]
    return pose, []


def parse_soil_map(
    spec: Mapping[str, Any] | None, base_dir: Path | None = None
) -> tuple[SoilClassMap | None, list[str]]:
    """A soil class map from ``{file, variable = "soil_class", classes = {1 = soil, ...}}`` (None: no map).

    Examples
    --------
    >>> parse_soil_map({"classes": {"1": "lunar-simulant"}})[1]
    ['scenario soil_map.file: missing (the netCDF file of soil classes)']
    """
    if spec is None:
        return None, []
    if not isinstance(spec, Mapping):
        return None, [f"scenario soil_map = {spec!r}: must be a table {{file, variable, classes}}"]
    problems = _unknown("soil_map", spec, SOIL_MAP_KEYS)
    if "file" not in spec:
        problems.append("scenario soil_map.file: missing (the netCDF file of soil classes)")
    classes = spec.get("classes")
    if not isinstance(classes, Mapping) or not classes:
        problems.append(
            f"scenario soil_map.classes = {classes!r}: must be a table from class number to soil preset or "
            "soil table, e.g. {1 = 'lunar-simulant', 2 = 'toyoura-sand'}"
        )
    if problems:
        return None, problems
    assert isinstance(classes, Mapping)
    path = _resolve(spec["file"], base_dir)
    variable = str(spec.get("variable", "soil_class"))
    file_key = _file_key(path)
    try:
        table_key = json.dumps(classes, sort_keys=True, default=repr)
    except (TypeError, ValueError):
        table_key = None
    key = None if file_key is None or table_key is None else ("soil_map", file_key, variable, table_key)
    try:
        soil_map = _cached(key, lambda: SoilClassMap.from_file(path, classes, variable))
    except UserInputError as exc:
        return None, [f"scenario soil_map: {exc}"]
    return soil_map, []
