"""The rover scenario: which keys a study's ``[scenario]`` table may set, and their checked values.

Shared by every rover backend (numpy and PyBullet), so that a study runs unchanged on either.
:func:`parse_scenario` turns a resolved scenario mapping (every key present, defaults filled in by
:meth:`uqmob.backend.BaseBackend.resolve_scenario`) into a :class:`RoverScenario`, collecting every
problem into one :class:`~uqmob.errors.ScenarioError` that names the key, the value and what is
allowed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from uqmob.backend import ScenarioKey
from uqmob.contract import is_real_number
from uqmob.errors import ScenarioError, UserInputError
from uqmob_numpy_rover.drive_plan import (
    ConstantDrive,
    ControllerOptions,
    DriveCommands,
    DrivePlan,
    DriveSegment,
    Geometry,
    WaypointFollower,
    parse_drive_keys,
    per_wheel_values,
)
from uqmob_numpy_rover.frames import Slope
from uqmob_numpy_rover.simulation import Drive
from uqmob_numpy_rover.step_size import AUTO, start_step
from uqmob_numpy_rover.vehicle import Vehicle, get_vehicle
from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain
from uqmob_terrain.scenario import StartPose, parse_soil_map, parse_start, parse_terrain
from uqmob_terrain.soil_map import SoilClassMap
from uqmob_terramechanics.soil import Soil, get_soil

SCENARIO_KEYS: tuple[ScenarioKey, ...] = (
    ScenarioKey(
        "soil", "soil preset name (lunar-simulant, toyoura-sand) or a table of soil numbers", "lunar-simulant"
    ),
    ScenarioKey(
        "slope_deg", "side-slope angle of the planar terrain [deg] in [0, 45]; 0 is flat ground", 10.0
    ),
    ScenarioKey(
        "heading_deg", "initial heading from the slope's contour line, positive toward uphill [deg]", 0.0
    ),
    ScenarioKey("duration_s", "simulated time [s], a whole multiple of output_interval_s", 60.0),
    ScenarioKey("wheel_speed_rad_s", "commanded wheel angular velocity [rad/s]: one number or four", 0.3),
    ScenarioKey(
        "steering_deg", "steering angle [deg], positive to the left: one number or four (held constant)", 0.0
    ),
    ScenarioKey(
        "dt_s",
        'integration step [s], or "auto": the longest step at which halving it moves the final '
        "positions by less than the backend's step_tolerance_m (see docs/rover.md)",
        AUTO,
    ),
    ScenarioKey("output_interval_s", "time between outputs [s], a whole multiple of dt_s", 0.5),
    ScenarioKey("vehicle", "table of vehicle fields overriding the paper's rover (see docs/rover.md)", None),
    ScenarioKey(
        "terrain",
        'the ground: {type = "plane", slope_deg, heading_deg} or {type = "heightmap", file, variable, '
        "interpolation} (see docs/terrain.md); absent: the plane of slope_deg and heading_deg",
        None,
    ),
    ScenarioKey(
        "start",
        "start pose on the map {x, y [m], heading_deg from world +x toward +y}; absent: origin, heading +x",
        None,
    ),
    ScenarioKey(
        "soil_map",
        "soil varying over the map: {file, variable, classes = {1 = preset or table, ...}}; absent: "
        "the one soil of `soil` everywhere",
        None,
    ),
    ScenarioKey(
        "drive",
        "timed wheel commands, [[scenario.drive]] entries {duration_s, wheel_speed_rad_s, steering_deg | "
        'curvature_1_m | turn = "on-spot" with yaw_rate_deg_s} (see docs/rover.md); absent: the constant '
        "wheel_speed_rad_s and steering_deg",
        None,
    ),
    ScenarioKey(
        "waypoints",
        "[[x, y], ...] world-frame points [m] the rover follows by pure pursuit, stopping at the last "
        "(see docs/rover.md); absent: no waypoint following",
        None,
    ),
    ScenarioKey(
        "controller",
        "waypoint follower options {lookahead_m = 0.3, speed_rad_s = 0.3, max_steering_deg = 30, "
        "goal_tolerance_m = 0.05, control_interval_s = 0.5, heading = 'course' or 'yaw'}; only with "
        "waypoints",
        None,
    ),
    ScenarioKey(
        "fields",
        "random soil fields, written by the study loader from [parameters.NAME] field = {...} tables "
        "(not set by hand)",
        None,
    ),
)

MAX_SLOPE_DEG = 45.0
#: The step ``dt_s = "auto"`` stands for until a backend has chosen one [s]: the longest step the
#: search starts from in numpy-rover (it divides the output interval, as a step must).
AUTO_START_S = 0.02


@dataclass(frozen=True)
class RoverScenario:
    """A checked scenario (angles in degrees as given; see :data:`SCENARIO_KEYS`).

    Examples
    --------
    >>> sc = parse_scenario({k.name: k.default for k in SCENARIO_KEYS})
    >>> sc.soil.name, sc.slope_deg, sc.n_steps, sc.output_every, sc.n_outputs, sc.dt_auto
    ('lunar-simulant', 10.0, 3000, 25, 121, True)
    """

    soil: Soil
    vehicle: Vehicle
    slope_deg: float
    heading_deg: float
    duration_s: float
    wheel_speed_rad_s: npt.NDArray[np.float64]  # (4,)
    steering_deg: npt.NDArray[np.float64]  # (4,)
    dt_s: float
    output_interval_s: float
    #: Whether the scenario asked for ``dt_s = "auto"`` (then ``dt_s`` is :data:`AUTO_START_S`
    #: fitted to the output interval, until the backend substitutes the step it chose).
    dt_auto: bool = False
    #: The ground (:mod:`uqmob_terrain`); the plane of ``slope_deg``/``heading_deg`` by default.
    terrain: Terrain = field(default_factory=PlaneTerrain)
    #: Where the rover starts and which way it faces.
    start: StartPose = field(default_factory=StartPose)
    #: Soil classes over the map (None: ``soil`` everywhere).
    soil_map: SoilClassMap | None = None
    #: Random soil fields, ``{name: field table}`` as the study loader wrote them (None: none).
    fields: Mapping[str, Any] | None = None
    #: The ``[[scenario.drive]]`` plan (None: none).
    drive_segments: tuple[DriveSegment, ...] | None = None
    #: The ``waypoints`` [m], shape (k, 2) (None: none).
    waypoints: npt.NDArray[np.float64] | None = None
    #: The waypoint follower's options (None without waypoints).
    controller: ControllerOptions | None = None

    @property
    def on_plane(self) -> bool:
        """Whether the ground is a plane through the origin (today's planar slope)."""
        return isinstance(self.terrain, PlaneTerrain)

    @property
    def n_steps(self) -> int:
        """Number of integration steps."""
        return round(self.duration_s / self.dt_s)

    @property
    def output_every(self) -> int:
        """Integration steps between outputs."""
        return round(self.output_interval_s / self.dt_s)

    @property
    def n_outputs(self) -> int:
        """Number of output times, t = 0 included."""
        return self.n_steps // self.output_every + 1

    def slope(self) -> Slope:
        """The terrain plane of this scenario."""
        return Slope(self.slope_deg, self.heading_deg)

    @property
    def constant_drive(self) -> bool:
        """Whether the wheels get the constant ``wheel_speed_rad_s`` and ``steering_deg`` (no plan)."""
        return self.drive_segments is None and self.waypoints is None

    def drive(self) -> Drive:
        """The wheels' commands at t = 0: joint speeds [rad/s] and steering angles [rad].

        The constant command, or a drive plan's or the waypoint follower's first (for the
        scenario's vehicle, the rover at its start pose).
        """
        if self.constant_drive:
            return Drive(self.wheel_speed_rad_s, np.deg2rad(self.steering_deg))
        start = np.array([[self.start.x, self.start.y, 0.0]])
        speed, steering = self.commands().at(0.0, start, np.array([math.radians(self.start.heading_deg)]))
        return Drive(np.array(speed[0]), np.array(steering[0]))

    def commands(self, vehicle: Vehicle | None = None) -> DriveCommands:
        """The wheels' commands over the run (:mod:`uqmob_numpy_rover.drive_plan`), a new object per run.

        ``vehicle`` (default the scenario's) sets the steering geometry: pass the per-sample vehicle
        when the wheelbase or track are uncertain.

        Examples
        --------
        >>> defaults = {k.name: k.default for k in SCENARIO_KEYS}
        >>> parse_scenario(defaults).commands().constant
        True
        >>> plan = parse_scenario({**defaults, "drive": [{"duration_s": 30.0, "wheel_speed_rad_s": 0.3},
        ...                        {"duration_s": 30.0, "wheel_speed_rad_s": 0.3, "curvature_1_m": 1.0}]})
        >>> commands = plan.commands()
        >>> commands.constant, commands.update_interval_s, commands.changes_at(30.0, 0.02)
        (False, 30.0, True)
        """
        geometry = Geometry.from_vehicle(vehicle or self.vehicle)
        if self.drive_segments is not None:
            return DrivePlan(self.drive_segments, geometry)
        if self.waypoints is not None:
            assert self.controller is not None
            return WaypointFollower(self.waypoints, self.controller, geometry, (self.start.x, self.start.y))
        return ConstantDrive(Drive(self.wheel_speed_rad_s, np.deg2rad(self.steering_deg)))


def parse_scenario(resolved: Mapping[str, Any]) -> RoverScenario:
    """Check a resolved scenario (all keys present) and convert it.

    Raises
    ------
    ScenarioError
        Listing every invalid value: key, value, what is allowed.

    Examples
    --------
    >>> defaults = {k.name: k.default for k in SCENARIO_KEYS}
    >>> parse_scenario({**defaults, "duration_s": -1.0})
    Traceback (most recent call last):
    ...
    uqmob.errors.ScenarioError: scenario duration_s = -1.0: must be a positive finite number
    """
    problems: list[str] = []

    def number(
        key: str,
        low: float = -math.inf,
        high: float = math.inf,
        positive: bool = False,
        alternative: str = "",
    ) -> float:
        value = resolved[key]
        ok = is_real_number(value) and math.isfinite(value)
        if ok and positive and not value > 0.0:
            ok = False
        if ok and not low <= value <= high:
            ok = False
        if not ok:
            if positive:
                allowed = "a positive finite number"
            elif math.isinf(low) and math.isinf(high):
                allowed = "a finite number"
            else:
                allowed = f"a number in [{low:g}, {high:g}]"
            problems.append(f"scenario {key} = {value!r}: must be {allowed}{alternative}")
            return math.nan
        return float(value)

    def per_wheel(key: str, limit: float) -> npt.NDArray[np.float64]:
        value = resolved[key]
        values = per_wheel_values(value, limit)
        if values is None:
            problems.append(
                f"scenario {key} = {value!r}: must be one number or four (front_left, front_right, "
                f"rear_left, rear_right), each finite with magnitude <= {limit:g}"
            )
            return np.zeros(4)
        return values

    soil = vehicle = None
    try:
        soil = get_soil(resolved["soil"])
    except UserInputError as exc:
        problems.append(f"scenario soil = {resolved['soil']!r}: {exc}")
    try:
        vehicle = get_vehicle(resolved["vehicle"])
    except UserInputError as exc:
        problems.append(f"scenario vehicle: {exc}")
    slope = number("slope_deg", 0.0, MAX_SLOPE_DEG)
    heading = number("heading_deg")
    duration = number("duration_s", positive=True)
    wheel_speed = per_wheel("wheel_speed_rad_s", 100.0)
    steering = per_wheel("steering_deg", 89.0)
    dt_auto = isinstance(resolved["dt_s"], str) and resolved["dt_s"] == AUTO
    dt = math.nan if dt_auto else number("dt_s", high=1.0, positive=True, alternative=f" or {AUTO!r}")
    interval = number("output_interval_s", positive=True)
    terrain, terrain_problems = parse_terrain(resolved.get("terrain"), None, slope, heading)
    problems += terrain_problems
    start, start_problems = parse_start(resolved.get("start"), terrain)
    problems += start_problems
    soil_map, soil_map_problems = parse_soil_map(resolved.get("soil_map"))
    problems += soil_map_problems
    fields = resolved.get("fields")
    if fields is not None and not isinstance(fields, Mapping):
        problems.append(f"scenario fields = {fields!r}: must be a table {{name = field table}}")
    spec, drive_problems = parse_drive_keys(
        resolved,
        duration,
        vehicle,
        (start.x, start.y) if start is not None else (0.0, 0.0),
        {k.name: k.default for k in SCENARIO_KEYS},
    )
    problems += drive_problems
    if dt_auto and math.isfinite(interval):
        dt = start_step(AUTO_START_S, interval)
    if not problems:
        ratio = interval / dt
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            problems.append(
                f"scenario output_interval_s = {resolved['output_interval_s']!r}: must be a whole multiple "
                f"of dt_s = {dt:g}"
            )
        outputs = duration / interval
        if outputs < 1.0 - 1e-9 or abs(outputs - round(outputs)) > 1e-6 * outputs:
            # else the run would end between two outputs and its last stretch would not be reported
            problems.append(
                f"scenario duration_s = {resolved['duration_s']!r}: must be a whole multiple of "
                f"output_interval_s = {interval:g} (the last output is at the end of the run)"
            )
    if problems:
        raise ScenarioError("; ".join(problems))
    assert soil is not None and vehicle is not None and terrain is not None and start is not None
    if isinstance(terrain, PlaneTerrain):  # the shorthand and the table name the same plane
        slope, heading = terrain.slope_deg, terrain.heading_deg
    return RoverScenario(
        soil=soil,
        vehicle=vehicle,
        slope_deg=slope,
        heading_deg=heading,
        duration_s=duration,
        wheel_speed_rad_s=wheel_speed,
        steering_deg=steering,
        dt_s=dt,
        output_interval_s=interval,
        dt_auto=dt_auto,
        terrain=terrain,
        start=start,
        soil_map=soil_map,
        fields=fields,
        drive_segments=spec.segments,
        waypoints=spec.waypoints,
        controller=spec.controller,
    )
