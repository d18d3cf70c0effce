"""The rover's output Dataset: the names, dims and units other parts of uqmob rely on.

Dims ``sample``, ``time`` and ``wheel`` (coordinates ``front_left``, ``front_right``, ``rear_left``,
``rear_right``). Variables: ``x``, ``y``, ``z`` [m] of the centre of mass in the world frame (x
along the initial heading, y horizontal to the left, uphill in the paper's side-slope scenario, z
up; see :mod:`uqmob_numpy_rover.frames`); ``roll``, ``pitch``, ``yaw`` [deg] (z-y-x Euler angles,
yaw unwrapped over time); ``energy`` [J], the work the wheel motors did since t = 0 (the
integral of the soil's resistive torque times the joint speed, summed over the wheels); per
wheel ``slip_ratio`` [1], ``slip_angle`` [deg], ``sinkage`` [m], ``fx``, ``fy``, ``fz`` [N] and
``torque`` [N m] in the wheel frame (the soil's action on the wheel); ``status`` per sample.
Shared by the numpy and PyBullet rover backends.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import xarray as xr

from uqmob.contract import SAMPLE, STATUS, TIME, WHEEL
from uqmob_numpy_rover.vehicle import WHEEL_NAMES

if TYPE_CHECKING:
    from uqmob_numpy_rover.scenario import RoverScenario
    from uqmob_numpy_rover.simulation import Trajectory

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class OutputSpec:
    """Units and long name of one output variable."""

    units: str
    long_name: str


BODY_OUTPUTS: dict[str, OutputSpec] = {
    "x": OutputSpec("m", "centre of mass x (along the initial heading)"),
    "y": OutputSpec("m", "centre of mass y (horizontal, left of the initial heading; uphill at heading 0)"),
    "z": OutputSpec("m", "centre of mass height"),
    "roll": OutputSpec("deg", "roll angle (z-y-x Euler; positive lifts the left side)"),
    "pitch": OutputSpec("deg", "pitch angle (z-y-x Euler; positive lowers the nose)"),
    "yaw": OutputSpec("deg", "yaw angle (z-y-x Euler; positive turns left)"),
    "energy": OutputSpec("J", "work done by the wheel motors since t = 0 (integral of torque x wheel speed)"),
}
WHEEL_OUTPUTS: dict[str, OutputSpec] = {
    "slip_ratio": OutputSpec("1", "longitudinal slip ratio, eq. (18)"),
    "slip_angle": OutputSpec("deg", "slip angle, eq. (19)"),
    "sinkage": OutputSpec("m", "wheel sinkage below the terrain surface"),
    "fx": OutputSpec("N", "drawbar pull on the wheel (wheel frame, forward)"),
    "fy": OutputSpec("N", "side force on the wheel (wheel frame, left)"),
    "fz": OutputSpec("N", "normal force on the wheel (terrain normal, up)"),
    "torque": OutputSpec("N m", "resistive torque on the wheel about its axle"),
}


#: The outputs of a run that follows ``waypoints``.
WAYPOINT_OUTPUTS: dict[str, OutputSpec] = {
    "cross_track_error": OutputSpec(
        "m", "signed distance of the centre of mass to the waypoint path, left positive"
    ),
    "time_to_goal": OutputSpec(
        "s", "when the rover came within the goal tolerance of the last waypoint (the deadline: not by then)"
    ),
}


def add_waypoint_outputs(out: xr.Dataset, commands: Any, trajectory: Trajectory | None = None) -> xr.Dataset:
    """``out`` with :data:`WAYPOINT_OUTPUTS` from the recorded path and the waypoint follower ``commands``.

    ``cross_track_error`` is (sample, time), ``time_to_goal`` (sample,); without a trajectory
    (an output template) both are empty.
    """
    n, n_t = out.sizes[SAMPLE], out.sizes[TIME]
    if trajectory is None or n == 0:
        cross, goal = np.empty((n, n_t)), np.empty(n)
    else:
        xy = trajectory.position[..., :2]
        cross = np.asarray(commands.cross_track_error(xy))
        goal = np.asarray(commands.time_to_goal(xy, trajectory.time))
    out = out.copy()
    for name, dims, values in (
        ("cross_track_error", (SAMPLE, TIME), cross),
        ("time_to_goal", (SAMPLE,), goal),
    ):
        spec = WAYPOINT_OUTPUTS[name]
        out[name] = (dims, values, {"units": spec.units, "long_name": spec.long_name})
    return out


def rover_dataset(
    sample: Sequence[Any] | npt.NDArray[Any],
    time: Array,
    body: Mapping[str, Array],
    wheels: Mapping[str, Array],
    status: Sequence[str],
    attrs: Mapping[str, Any] | None = None,
) -> xr.Dataset:
    """Assemble the output Dataset.

    Parameters
    ----------
    sample : sequence
        The ``sample`` coordinate.
    time : ndarray, shape (t,)
        Output times [s].
    body : mapping
        Every name of :data:`BODY_OUTPUTS` to an array (sample, time), angles in degrees.
    wheels : mapping
        Every name of :data:`WHEEL_OUTPUTS` to an array (sample, time, wheel), angles in degrees.
    status : sequence of str
        ``"ok"`` or the reason a sample failed.
    attrs : mapping, optional
        Dataset attributes (e.g. the scenario).

    Examples
    --------
    >>> n, t = 2, 3
    >>> ds = rover_dataset([0, 1], np.arange(t) * 0.5,
    ...                    {k: np.zeros((n, t)) for k in BODY_OUTPUTS},
    ...                    {k: np.zeros((n, t, 4)) for k in WHEEL_OUTPUTS}, ["ok", "ok"])
    >>> dict(ds.sizes), ds["slip_angle"].attrs["units"], ds["time"].attrs["units"]
    ({'sample': 2, 'time': 3, 'wheel': 4}, 'deg', 's')
    """
    data: dict[str, Any] = {}
    for name, spec in BODY_OUTPUTS.items():
        data[name] = (
            (SAMPLE, TIME),
            np.asarray(body[name]),
            {"units": spec.units, "long_name": spec.long_name},
        )
    for name, spec in WHEEL_OUTPUTS.items():
        data[name] = (
            (SAMPLE, TIME, WHEEL),
            np.asarray(wheels[name]),
            {"units": spec.units, "long_name": spec.long_name},
        )
    data[STATUS] = (
        SAMPLE,
        np.asarray(list(status), dtype=object),
        {"long_name": "'ok' or why the run failed"},
    )
    coords = {
        SAMPLE: np.asarray(sample),
        TIME: (TIME, np.asarray(time, dtype=np.float64), {"units": "s", "long_name": "simulated time"}),
        WHEEL: (WHEEL, np.asarray(WHEEL_NAMES, dtype=object), {"long_name": "wheel"}),
    }
    return xr.Dataset(data, coords=coords, attrs=dict(attrs or {}))


def trajectory_dataset(
    trajectory: Trajectory,
    sample: Sequence[Any] | npt.NDArray[Any],
    status: Sequence[str],
    scenario: RoverScenario,
    backend: str,
) -> xr.Dataset:
    """The output Dataset of a run: a :class:`~uqmob_numpy_rover.simulation.Trajectory` in contract units.

    Angles go from radians to degrees (yaw unwrapped over time); the attributes record the
    backend's name and the scenario's soil, slope, heading and step.

    Parameters
    ----------
    trajectory : Trajectory
        What the run recorded (arrays over sample, time, ...).
    sample : sequence
        The ``sample`` coordinate.
    status : sequence of str
        ``"ok"`` or why each sample failed (may differ from ``trajectory.status``).
    scenario : RoverScenario
        The parsed scenario of the run.
    backend : str
        Name of the backend that ran it (``attrs["backend"]``).

    Examples
    --------
    >>> from uqmob_numpy_rover.backend import NumpyRover
    >>> from uqmob_numpy_rover.scenario import parse_scenario
    >>> from uqmob_numpy_rover.simulation import run
    >>> rover = NumpyRover()
    >>> sc = parse_scenario(rover.resolve_scenario({"duration_s": 0.1, "output_interval_s": 0.1}))
    >>> values = {k: np.array([p.nominal]) for k, p in rover.parameters().items()}
    >>> traj = run(rover.build_system(sc, values, 1), sc.duration_s, sc.dt_s, sc.output_interval_s)
    >>> ds = trajectory_dataset(traj, [0], traj.status, sc, backend="numpy-rover")
    >>> ds.attrs["backend"], round(float(ds["roll"][0, 0]), 3), ds["roll"].attrs["units"]
    ('numpy-rover', 10.0, 'deg')
    """
    angles = np.rad2deg(trajectory.roll_pitch_yaw)
    yaw = np.rad2deg(np.unwrap(trajectory.roll_pitch_yaw[..., 2], axis=1))
    position = trajectory.position
    body = {
        "x": position[..., 0],
        "y": position[..., 1],
        "z": position[..., 2],
        "roll": angles[..., 0],
        "pitch": angles[..., 1],
        "yaw": yaw,
        "energy": trajectory.energy,
    }
    f = trajectory.wheel_forces
    wheels = {
        "slip_ratio": trajectory.slip_ratio,
        "slip_angle": np.rad2deg(trajectory.slip_angle),
        "sinkage": trajectory.sinkage,
        "fx": f[..., 0],
        "fy": f[..., 1],
        "fz": f[..., 2],
        "torque": f[..., 3],
    }
    attrs = {
        "backend": backend,
        "soil": scenario.soil.name,
        "slope_deg": scenario.slope_deg,
        "heading_deg": scenario.heading_deg,
        "dt_s": scenario.dt_s,
    }
    return rover_dataset(sample, trajectory.time, body, wheels, status, attrs)
