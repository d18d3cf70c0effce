"""Drive plans: what the rover's wheels are told over time, for every rover backend.

A scenario commands the wheels in one of three ways (mutually exclusive, see docs/rover.md,
"Drive plans and waypoints"):

- the constant ``wheel_speed_rad_s`` / ``steering_deg`` of today (:class:`ConstantDrive`);
- ``[[scenario.drive]]``, a sequence of timed commands: straight runs, arcs of a given curvature,
  turns on the spot, stops (:class:`DrivePlan`);
- ``waypoints = [[x, y], ...]`` followed by a pure-pursuit controller on the rover's measured pose
  (:class:`WaypointFollower`), which stops the rover inside the goal tolerance of the last one.

Each is a :class:`DriveCommands`: ``at(t, position, yaw)`` gives the wheel speeds and steering
angles of every sample from time ``t`` on, held until the backend asks again; ``changes_at(t, dt)``
says whether the commands may have changed since the step before ``t`` (so a backend may ask at
every integration step, or only when that is true); ``constant`` is True only for today's constant
command, for which a backend keeps its fast path.

The steering geometry (double Ackermann about the body centre, and the turn on the spot) is exact
for the vehicle's wheelbase and track, which may be arrays over samples:

>>> import numpy as np
>>> steering, factor = ackermann(1.0, 0.165, 0.12)  # a left turn of radius 1 m
>>> np.rad2deg(steering).round(2).tolist()  # front_left, front_right, rear_left, rear_right
[10.62, 8.38, -10.62, -8.38]
>>> factor.round(4).tolist()  # each wheel's speed over the body centre's
[0.8953, 1.1321, 0.8953, 1.1321]
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from uqmob.contract import is_real_number
from uqmob.errors import did_you_mean
from uqmob_numpy_rover.vehicle import AXLE_SIGN, SIDE_SIGN, FloatOrArray, Vehicle

Array = npt.NDArray[np.float64]

#: The steering joints' limit [deg] (the scenario's ``steering_deg`` allows magnitudes up to this).
MAX_STEERING_DEG = 89.0
#: The largest wheel speed a command may ask for [rad/s] (as for ``wheel_speed_rad_s``).
MAX_WHEEL_SPEED = 100.0
#: ``turn = "on-spot"``: every wheel steered so its axle points at the body centre.
ON_SPOT = "on-spot"
#: The keys of one ``[[scenario.drive]]`` entry.
DRIVE_ENTRY_KEYS = (
    "duration_s",
    "wheel_speed_rad_s",
    "steering_deg",
    "curvature_1_m",
    "turn",
    "yaw_rate_deg_s",
)
#: The ``controller`` options of waypoint following and their defaults.
CONTROLLER_DEFAULTS: Mapping[str, Any] = {
    "lookahead_m": 0.3,
    "speed_rad_s": 0.3,
    "max_steering_deg": 30.0,
    "goal_tolerance_m": 0.05,
    "control_interval_s": 0.5,
    "heading": "course",
}
#: What the controller takes as the rover's heading: its direction of travel or its yaw.
HEADINGS = ("course", "yaw")
#: Times closer than this are the same instant [s] (output times are rounded to the nanosecond).
TIME_TOLERANCE_S = 1e-9


# -- steering geometry ------------------------------------------------------------------------


def wheel_positions(half_base: FloatOrArray, half_track: FloatOrArray) -> tuple[Array, Array]:
    """The wheel centres' body-frame ``x`` and ``y`` [m], shape (..., 4), from the half wheelbase and track.

    Examples
    --------
    >>> [v.tolist() for v in wheel_positions(0.165, 0.12)]
    [[0.165, 0.165, -0.165, -0.165], [0.12, -0.12, 0.12, -0.12]]
    """
    a = np.asarray(half_base, dtype=np.float64)[..., None] * AXLE_SIGN
    b = np.asarray(half_track, dtype=np.float64)[..., None] * SIDE_SIGN
    return a, b


def ackermann(
    curvature: FloatOrArray, half_base: FloatOrArray, half_track: FloatOrArray
) -> tuple[Array, Array]:
    """Steering angles [rad] and wheel-speed factors for an arc of the body centre, shape (..., 4).

    Double Ackermann about the body centre: the turn centre lies on the body's ``y`` axis at
    ``1 / curvature`` (left positive), front wheels steer toward the turn, rear wheels away, and
    every wheel rolls perpendicular to the line from the turn centre to it. For a rigid body
    turning at ``W = v kappa``, wheel ``k`` at ``(a, b)`` moves at ``v (1 - b kappa, a kappa)``, so its
    steering angle is ``atan(a kappa / (1 - b kappa))`` and its ground speed is the body centre's
    ``v`` times ``factor = sign(1 - b kappa) hypot(1 - b kappa, a kappa)`` (negative: the wheel
    rolls backward, for a turn centre between the wheels). Straight ahead is ``kappa = 0``.

    Examples
    --------
    >>> steering, factor = ackermann(0.0, 0.165, 0.12)
    >>> steering.tolist(), factor.tolist()
    ([0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0])
    """
    a, b = wheel_positions(half_base, half_track)
    kappa = np.asarray(curvature, dtype=np.float64)[..., None]
    along, across = 1.0 - b * kappa, a * kappa
    with np.errstate(divide="ignore", invalid="ignore"):
        steering = np.where(along == 0.0, np.sign(across) * 0.5 * np.pi, np.arctan(across / along)) + 0.0
    factor = np.where(along < 0.0, -1.0, 1.0) * np.hypot(along, across)
    return steering, factor


def max_curvature(max_steering_rad: float, half_base: FloatOrArray, half_track: FloatOrArray) -> Array:
    """The largest curvature [1/m] at which no wheel of :func:`ackermann` steers beyond ``max_steering_rad``.

    The inner front (and rear) wheel steers most: ``tan d = a kappa / (1 - b kappa)`` gives
    ``kappa = tan d / (a + b tan d)``.

    Examples
    --------
    >>> kappa = float(max_curvature(np.deg2rad(30.0), 0.165, 0.12))
    >>> round(kappa, 4), round(float(np.rad2deg(ackermann(kappa, 0.165, 0.12)[0][0])), 6)
    (2.4643, 30.0)
    """
    tan = math.tan(max_steering_rad)
    return np.asarray(tan / (np.asarray(half_base) + np.asarray(half_track) * tan), dtype=np.float64)


def on_spot(
    yaw_rate_rad_s: FloatOrArray, half_base: FloatOrArray, half_track: FloatOrArray, radius: float
) -> tuple[Array, Array]:
    """Wheel speeds [rad/s] and steering [rad] of a turn on the spot at ``yaw_rate_rad_s`` (left positive).

    Each wheel is steered so that its axle points at the body centre (``-atan(a / b)``: about
    54 deg for the paper's rover, inside the 89 deg limit) and spins at the speed of its centre
    about the body centre, ``W hypot(a, b) / r``; the left wheels roll backward for a left turn.

    Examples
    --------
    >>> speed, steering = on_spot(0.1, 0.165, 0.12, 0.055)
    >>> speed.round(4).tolist(), np.rad2deg(steering).round(2).tolist()
    ([-0.3709, 0.3709, -0.3709, 0.3709], [-53.97, 53.97, 53.97, -53.97])
    """
    a, b = wheel_positions(half_base, half_track)
    steering = -np.arctan(a / b)
    rate = np.asarray(yaw_rate_rad_s, dtype=np.float64)[..., None]
    # velocity of the wheel centre W z x (a, b) = W (-b, a), along the rolling direction (cos d, sin d)
    speed = rate * (-b * np.cos(steering) + a * np.sin(steering)) / radius
    return speed, np.broadcast_to(steering, speed.shape).copy()


def kinematic_arc_end(
    wheel_speed_rad_s: float,
    wheel_radius_m: float,
    curvature_1_m: float,
    duration_s: float,
    slip_ratio: float = 0.0,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> tuple[float, float, float]:
    """Where a rover on a kinematic arc ends: ``(x, y, yaw)`` [m, m, rad] of its body centre.

    The reference for "an arc on flat ground ends where the kinematic arc predicts, corrected for
    the slip the run reports". The body centre moves along its heading at
    ``v = r w (1 - s)`` (the driving slip ratio ``s = (r w - v) / (r w)``, the run's mean over the
    wheels and the time) and turns at ``v kappa``; after ``T`` seconds it has turned by
    ``psi = v kappa T`` and, from ``start = (x0, y0, yaw0)``, stands at
    ``x0 + (sin(yaw0 + psi) - sin yaw0) / kappa``, ``y0 - (cos(yaw0 + psi) - cos yaw0) / kappa``
    (straight ahead by ``v T`` for ``kappa = 0``). ``wheel_speed_rad_s`` is the body centre's
    equivalent wheel speed (a :class:`DrivePlan` arc's ``wheel_speed_rad_s``). Lateral slip
    (a slope's drift) is not part of it: compare on flat ground.

    Examples
    --------
    >>> x, y, yaw = kinematic_arc_end(0.3, 0.055, 0.0, 10.0, slip_ratio=0.2)
    >>> round(x, 6), y, yaw  # 10 s at 16.5 mm/s of rim speed, 20 % slip
    (0.132, 0.0, 0.0)
    """
    x0, y0, yaw0 = start
    v = wheel_radius_m * wheel_speed_rad_s * (1.0 - slip_ratio)
    turned = v * curvature_1_m * duration_s
    if curvature_1_m == 0.0:
        return x0 + v * duration_s * math.cos(yaw0), y0 + v * duration_s * math.sin(yaw0), yaw0
    yaw = yaw0 + turned
    return (
        x0 + (math.sin(yaw) - math.sin(yaw0)) / curvature_1_m,
        y0 - (math.cos(yaw) - math.cos(yaw0)) / curvature_1_m,
        yaw,
    )


@dataclass(frozen=True)
class Geometry:
    """What the steering needs of the vehicle: half wheelbase and track [m] (floats or (n,)), wheel radius."""

    half_base: FloatOrArray = 0.165
    half_track: FloatOrArray = 0.12
    radius: float = 0.055

    @classmethod
    def from_vehicle(cls, vehicle: Vehicle) -> Geometry:
        """The geometry of ``vehicle`` (array fields over samples stay arrays)."""
        return cls(0.5 * vehicle.wheelbase, 0.5 * vehicle.track, float(vehicle.wheel_radius))


# -- the commands -----------------------------------------------------------------------------


class DriveCommands(ABC):
    """What a rover backend asks for the wheels' commands (the interface every drive obeys).

    Attributes
    ----------
    constant : bool
        True only for the constant command of ``wheel_speed_rad_s``/``steering_deg``: the backend
        may keep its fast path (``drive`` holds the command), results bit-identical to before.
    update_interval_s : float
        How often the commands may change [s] (``inf``: never). A backend that calls :meth:`at` at
        every multiple of it (on its step grid) or whenever :meth:`changes_at` is true gets every
        change; calling at every integration step is also correct and cheap.
    goal : ndarray, shape (2,), or None
        The last waypoint (world ``x``, ``y`` [m]); None without waypoints.

    Notes
    -----
    One object per run: :class:`WaypointFollower` keeps each sample's progress along the path
    between calls and starts afresh when ``t`` goes back (a new run from ``t = 0``) or the number
    of samples changes, so pass every sample of the batch at every call (a failed sample's frozen
    pose is fine). Returned arrays are read-only views; copy before writing into them.
    """

    constant: bool = False
    update_interval_s: float = math.inf
    goal: Array | None = None

    @abstractmethod
    def at(self, t: float, position: Array, yaw: Array) -> tuple[Array, Array]:
        """The commands from time ``t`` on, held until the next call.

        Parameters
        ----------
        t : float
            Time [s] since the start of the run.
        position : ndarray, shape (n, 3)
            Every sample's centre of mass, world frame [m].
        yaw : ndarray, shape (n,)
            Every sample's yaw [rad] (z-y-x Euler angle: the heading of the body's ``x`` axis
            projected on the horizontal, from world ``+x`` toward ``+y``).

        Returns
        -------
        wheel_speed : ndarray, shape (n, 4)
            Joint speeds [rad/s], wheel order front_left, front_right, rear_left, rear_right.
        steering : ndarray, shape (n, 4)
            Steering angles [rad], positive to the left.
        """

    def change_times(self) -> Sequence[float]:
        """Every time at which the commands may change, ascending (besides ``t = 0``)."""
        return ()

    def changes_at(self, t: float, dt: float) -> bool:
        """Whether the commands may change in ``(t - dt, t]`` (always at ``t = 0``): then call :meth:`at`.

        A change between two steps is applied at the first step at or after it.
        """
        if t <= TIME_TOLERANCE_S:
            return True
        times = self.change_times()
        i = bisect.bisect_right(times, t + TIME_TOLERANCE_S)
        return i > 0 and times[i - 1] > t - dt + TIME_TOLERANCE_S

    def time_to_goal(self, path_xy: Array, times: Array) -> Array:
        """When each sample first came within the goal tolerance, shape (n,) [s]; NaN: never, or no goal."""
        return np.full(np.shape(path_xy)[0], np.nan)

    def cross_track_error(self, path_xy: Array) -> Array:
        """Signed distance to the waypoint path, left positive, shape (n, t) [m]; NaN without waypoints."""
        return np.full(np.shape(path_xy)[:2], np.nan)


def _hold(command: Array, n: int) -> Array:
    out = np.broadcast_to(command, (n, 4))
    return out


class ConstantDrive(DriveCommands):
    """Today's constant command: ``drive`` (a :class:`~uqmob_numpy_rover.simulation.Drive`) for the whole run.

    Examples
    --------
    >>> from uqmob_numpy_rover.simulation import Drive
    >>> commands = ConstantDrive(Drive(np.full(4, 0.3), np.zeros(4)))
    >>> speed, steering = commands.at(0.0, np.zeros((2, 3)), np.zeros(2))
    >>> commands.constant, speed.shape, commands.changes_at(5.0, 0.02)
    (True, (2, 4), False)
    """

    constant = True

    def __init__(self, drive: Any) -> None:
        self.drive = drive
        self._speed = np.asarray(drive.wheel_speed, dtype=np.float64)
        self._steering = np.asarray(drive.steering, dtype=np.float64)

    def at(self, t: float, position: Array, yaw: Array) -> tuple[Array, Array]:
        n = len(position)
        return _hold(self._speed, n), _hold(self._steering, n)


@dataclass(frozen=True)
class DriveSegment:
    """One ``[[scenario.drive]]`` entry, checked: from ``start_s`` to ``end_s`` [s].

    Exactly one way of steering: ``steering_deg`` (per wheel, held), ``curvature_1_m`` (an arc of
    the body centre by :func:`ackermann`, ``wheel_speed_rad_s`` the body centre's equivalent), or a
    turn on the spot (``on_spot``) at ``yaw_rate_deg_s`` or at the wheel speed ``wheel_speed_rad_s[0]``
    (positive turning left).
    """

    start_s: float
    end_s: float
    wheel_speed_rad_s: Array = field(default_factory=lambda: np.zeros(4))
    steering_deg: Array = field(default_factory=lambda: np.zeros(4))
    curvature_1_m: float | None = None
    on_spot: bool = False
    yaw_rate_deg_s: float | None = None

    @property
    def kind(self) -> str:
        """``"wheels"``, ``"arc"`` or ``"on-spot"``."""
        return ON_SPOT if self.on_spot else "arc" if self.curvature_1_m is not None else "wheels"

    def command(self, geometry: Geometry) -> tuple[Array, Array]:
        """Wheel speeds [rad/s] and steering [rad], shape (4,) or (n, 4) for per-sample geometry."""
        if self.on_spot:
            a_b = np.hypot(np.asarray(geometry.half_base), np.asarray(geometry.half_track))
            rate = (
                np.deg2rad(self.yaw_rate_deg_s)
                if self.yaw_rate_deg_s is not None
                else self.wheel_speed_rad_s[0] * geometry.radius / a_b
            )
            return on_spot(rate, geometry.half_base, geometry.half_track, geometry.radius)
        if self.curvature_1_m is not None:
            steering, factor = ackermann(self.curvature_1_m, geometry.half_base, geometry.half_track)
            return self.wheel_speed_rad_s[0] * factor, steering
        return self.wheel_speed_rad_s.copy(), np.deg2rad(self.steering_deg)


class DrivePlan(DriveCommands):
    """Timed commands, one :class:`DriveSegment` after another; after the last, the wheels stand still.

    After the plan's last segment (when the durations add up to less than ``duration_s``) the
    wheels are stopped (speed 0) and keep the last segment's steering.

    Examples
    --------
    >>> plan = DrivePlan(
    ...     [DriveSegment(0.0, 10.0, np.full(4, 0.3)),
    ...      DriveSegment(10.0, 12.5, np.full(4, 0.1), on_spot=True)],
    ...     Geometry(),
    ... )
    >>> plan.update_interval_s, plan.change_times(), plan.changes_at(10.0, 0.02), plan.changes_at(10.02, 0.02)
    (2.5, (10.0, 12.5), True, False)
    >>> [s.round(3).tolist() for s in plan.at(11.0, np.zeros((1, 3)), np.zeros(1))[0]]
    [[-0.1, 0.1, -0.1, 0.1]]
    >>> plan.at(13.0, np.zeros((1, 3)), np.zeros(1))[0].tolist()  # stopped
    [[0.0, 0.0, 0.0, 0.0]]
    """

    def __init__(self, segments: Sequence[DriveSegment], geometry: Geometry) -> None:
        if not segments:
            raise ValueError("a drive plan needs at least one segment")
        self.segments = tuple(segments)
        self.geometry = geometry
        commands = [s.command(geometry) for s in self.segments]
        commands.append((np.zeros_like(commands[-1][0]), commands[-1][1]))  # stopped after the plan
        self._commands = [(np.asarray(w), np.asarray(s)) for w, s in commands]
        for speed, steering in self._commands:
            speed.flags.writeable = False
            steering.flags.writeable = False
        self._ends = [s.end_s for s in self.segments]
        self.update_interval_s = _common_interval(self._ends)

    def change_times(self) -> Sequence[float]:
        return tuple(self._ends)

    def segment_index(self, t: float) -> int:
        """Which segment runs at ``t`` (``len(segments)``: after the plan)."""
        return bisect.bisect_right(self._ends, t + TIME_TOLERANCE_S)

    def at(self, t: float, position: Array, yaw: Array) -> tuple[Array, Array]:
        speed, steering = self._commands[self.segment_index(t)]
        n = len(position)
        return _hold(speed, n), _hold(steering, n)


def _common_interval(times: Sequence[float]) -> float:
    """The longest interval of which every time is a whole multiple (to a microsecond)."""
    fractions = [Fraction(t).limit_denominator(1_000_000) for t in times]
    numerator = 0
    denominator = 1
    for f in fractions:
        denominator = denominator * f.denominator // math.gcd(denominator, f.denominator)
    for f in fractions:
        numerator = math.gcd(numerator, f.numerator * (denominator // f.denominator))
    return numerator / denominator if numerator else math.inf


# -- the waypoint path ------------------------------------------------------------------------


class Polyline:
    """The path the waypoint follower tracks: the start and every waypoint, joined by straight segments.

    Positions are located on it by their progress (arc length from the start [m]); the nearest
    point is searched only ahead of the progress already made, within ``window`` metres, so a path
    that crosses or closes on itself is followed in order.

    Examples
    --------
    >>> line = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    >>> line.length, line.point_at(np.array([1.5])).tolist()
    (2.0, [[1.0, 0.5]])
    >>> progress, signed = line.locate(np.array([[0.5, -0.1]]), np.zeros(1), 1.0)
    >>> progress.tolist(), signed.round(6).tolist()  # 0.1 m to the right of the first segment
    ([0.5], [-0.1])
    """

    def __init__(self, points: Array) -> None:
        points = np.asarray(points, dtype=np.float64)
        keep = np.ones(len(points), dtype=bool)
        keep[1:] = np.any(np.diff(points, axis=0) != 0.0, axis=1)  # drop repeated points
        self.points = points[keep]
        if len(self.points) < 2:
            raise ValueError("a path needs two distinct points")
        self.delta = np.diff(self.points, axis=0)  # (m, 2)
        self.lengths = np.hypot(self.delta[:, 0], self.delta[:, 1])
        self.starts = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])
        self.length = float(self.lengths.sum())
        self.normals = np.stack([-self.delta[:, 1], self.delta[:, 0]], axis=1) / self.lengths[:, None]
        # at a vertex the side is judged against the mean of the two segments' left normals
        vertex = self.normals[:-1] + self.normals[1:] if len(self.normals) > 1 else self.normals
        self.vertex_normals = vertex / np.maximum(np.hypot(vertex[:, 0], vertex[:, 1]), 1e-300)[:, None]

    @property
    def last_segment_start(self) -> float:
        """Progress [m] at which the last segment begins."""
        return float(self.starts[-1])

    def point_at(self, progress: Array) -> Array:
        """The path's points at ``progress`` [m] (clipped to the path), shape (n, 2)."""
        s = np.clip(progress, 0.0, self.length)
        j = np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.lengths) - 1)
        u = (s - self.starts[j]) / self.lengths[j]
        return np.asarray(self.points[j] + u[:, None] * self.delta[j])

    def locate(self, xy: Array, progress: Array, window: float) -> tuple[Array, Array]:
        """The nearest point in ``[progress, progress + window]`` of each position ``xy`` (n, 2).

        Returns its progress [m] (never behind ``progress``) and the signed distance to it, left of
        the path positive [m].
        """
        rel = xy[:, None, :] - self.points[None, :-1, :]  # (n, m, 2)
        u = np.einsum("nmk,mk->nm", rel, self.delta) / self.lengths**2
        low = (progress[:, None] - self.starts) / self.lengths
        high = (progress[:, None] + window - self.starts) / self.lengths
        valid = (low <= 1.0) & (high >= 0.0)
        u = np.clip(u, np.maximum(low, 0.0), np.minimum(high, 1.0))
        # the path's end is always a candidate (progress may round past it): the end point itself
        # where the last segment lies outside the window (clipped into the window, u would name a
        # point on the segment's backward extension, not on the path)
        u[:, -1] = np.where(valid[:, -1], u[:, -1], 1.0)
        valid[:, -1] = True
        offset = rel - u[..., None] * self.delta
        distance = np.where(valid, np.hypot(offset[..., 0], offset[..., 1]), np.inf)
        j = np.argmin(distance, axis=1)
        rows = np.arange(len(xy))
        uj, off = u[rows, j], offset[rows, j]
        normal = self.normals[j]
        inner = len(self.lengths) - 1
        at_start = (uj <= 0.0) & (j > 0)
        at_end = (uj >= 1.0) & (j < inner)
        normal = np.where(at_start[:, None], self.vertex_normals[np.maximum(j - 1, 0)], normal)
        normal = np.where(at_end[:, None], self.vertex_normals[np.minimum(j, max(inner - 1, 0))], normal)
        side = np.where(np.einsum("nk,nk->n", off, normal) < 0.0, -1.0, 1.0)
        new_progress = np.maximum(progress, self.starts[j] + uj * self.lengths[j])
        return new_progress, side * distance[rows, j]


@dataclass(frozen=True)
class ControllerOptions:
    """The waypoint follower's options (``controller = {...}``; defaults :data:`CONTROLLER_DEFAULTS`).

    Attributes
    ----------
    lookahead_m : float
        Pure pursuit aims at the path point this far [m] ahead of the rover's nearest point on it.
    speed_rad_s : float
        Wheel speed [rad/s] of the body centre (each wheel's by :func:`ackermann`).
    max_steering_deg : float
        No wheel steers beyond this [deg] (the curvature is limited by :func:`max_curvature`).
    goal_tolerance_m : float
        The rover stops (wheel speed 0) within this distance [m] of the last waypoint.
    control_interval_s : float
        The controller reads the pose and updates the commands every this many seconds.
    heading : {"course", "yaw"}
        The direction pure pursuit steers: ``"course"``, the direction the rover travelled since the
        last update (its yaw where it moved less than a tenth of its rim travel, or more than 90 deg
        from its yaw, and at the first update), which steers the slipping rover's motion itself
        onto the path; ``"yaw"``, the body's heading (classic pure pursuit: a rover crabbing at a
        steady slip angle ``beta`` settles ``lookahead_m tan(beta)`` to the side of the path).
    """

    lookahead_m: float = CONTROLLER_DEFAULTS["lookahead_m"]
    speed_rad_s: float = CONTROLLER_DEFAULTS["speed_rad_s"]
    max_steering_deg: float = CONTROLLER_DEFAULTS["max_steering_deg"]
    goal_tolerance_m: float = CONTROLLER_DEFAULTS["goal_tolerance_m"]
    control_interval_s: float = CONTROLLER_DEFAULTS["control_interval_s"]
    heading: str = CONTROLLER_DEFAULTS["heading"]


class WaypointFollower(DriveCommands):
    """Pure pursuit along the waypoints on the rover's measured pose; stops inside the goal tolerance.

    Every ``control_interval_s`` (at ``t = 0, T, 2T, ...``) each sample's nearest point on the path
    (ahead of its progress so far) is found, the target is the path point ``lookahead_m`` further
    on (the last waypoint near the end), and the body centre is steered on the circle through the
    target tangent to its heading: curvature ``2 y / d^2`` (``y`` the target's lateral offset in the
    body frame, ``d`` its distance; a target behind turns at the limit toward it), limited so that
    no wheel steers beyond ``max_steering_deg``, turned into steering angles and wheel speeds by
    :func:`ackermann`. A sample whose progress has reached the last segment and which is within
    ``goal_tolerance_m`` of the last waypoint stops (wheel speed 0, steering held) for the rest of
    the run; the run's end (``duration_s``) is the deadline.

    Parameters
    ----------
    waypoints : ndarray, shape (k, 2)
        World ``x``, ``y`` [m].
    options : ControllerOptions
    geometry : Geometry
    start : (float, float)
        Where the path begins (the rover's start position).

    Examples
    --------
    >>> follow = WaypointFollower(np.array([[1.0, 0.0]]), ControllerOptions(), Geometry())
    >>> speed, steering = follow.at(0.0, np.array([[0.0, 0.1, 0.1]]), np.zeros(1))
    >>> bool((steering[0, :2] < 0).all()), speed.round(3).tolist()  # left of the path: steer right
    (True, [[0.385, 0.249, 0.385, 0.249]])
    >>> follow.at(0.5, np.array([[0.98, 0.0, 0.1]]), np.zeros(1))[0].tolist()  # at the goal
    [[0.0, 0.0, 0.0, 0.0]]
    """

    def __init__(
        self,
        waypoints: Array,
        options: ControllerOptions,
        geometry: Geometry,
        start: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.options = options
        self.geometry = geometry
        self.path = Polyline(np.vstack([np.asarray(start, dtype=np.float64)[None, :], waypoints]))
        self._goal: Array = np.array(self.path.points[-1])
        self.goal = self._goal
        self.update_interval_s = float(options.control_interval_s)
        self.kappa_max = max_curvature(
            math.radians(options.max_steering_deg), geometry.half_base, geometry.half_track
        )
        self._last_t = math.inf
        self._next_update = 0.0
        self._progress: Array = np.zeros(0)
        self._stopped: npt.NDArray[np.bool_] = np.zeros(0, dtype=bool)
        self._speed: Array = np.zeros((0, 4))
        self._steering: Array = np.zeros((0, 4))
        self._last_xy: Array | None = None

    def _window(self) -> float:
        # how far along the path the nearest point may move between two updates: the look-ahead,
        # plus twice what the fastest wheel can roll in one interval
        travel = abs(self.options.speed_rad_s) * self.geometry.radius * self.options.control_interval_s
        return float(self.options.lookahead_m + 4.0 * travel + self.options.goal_tolerance_m)

    def reset(self, n: int) -> None:
        """Start afresh for ``n`` samples (no progress, none stopped)."""
        self._progress = np.zeros(n)
        self._stopped = np.zeros(n, dtype=bool)
        self._speed = np.zeros((n, 4))
        self._steering = np.zeros((n, 4))
        self._next_update = 0.0
        self._last_xy = None

    def changes_at(self, t: float, dt: float) -> bool:
        interval = self.options.control_interval_s
        if t <= TIME_TOLERANCE_S:
            return True
        return math.floor((t + TIME_TOLERANCE_S) / interval) > math.floor(
            (t - dt + TIME_TOLERANCE_S) / interval
        )

    def curvature(self, xy: Array, yaw: Array, target: Array) -> Array:
        """Pure pursuit's curvature [1/m] toward ``target`` (n, 2), limited to ``kappa_max``."""
        dx, dy = (target - xy).T
        cos, sin = np.cos(yaw), np.sin(yaw)
        ahead, left = cos * dx + sin * dy, -sin * dx + cos * dy
        d2 = ahead**2 + left**2
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(d2 > 0.0, 2.0 * left / d2, 0.0)
        limit = np.broadcast_to(self.kappa_max, kappa.shape)
        behind = ahead <= 0.0
        kappa = np.where(behind, np.where(left < 0.0, -limit, limit), kappa)
        return np.asarray(np.clip(kappa, -limit, limit))

    def at(self, t: float, position: Array, yaw: Array) -> tuple[Array, Array]:
        n = len(position)
        if t < self._last_t - TIME_TOLERANCE_S or n != len(self._progress):
            self.reset(n)
        self._last_t = t
        if t >= self._next_update - TIME_TOLERANCE_S:
            self._update(np.asarray(position)[:, :2], np.asarray(yaw, dtype=np.float64))
            interval = self.options.control_interval_s
            self._next_update = (math.floor((t + TIME_TOLERANCE_S) / interval) + 1) * interval
        speed, steering = self._speed.view(), self._steering.view()
        speed.flags.writeable = False
        steering.flags.writeable = False
        return speed, steering

    def heading(self, xy: Array, yaw: Array) -> Array:
        """The heading [rad] pure pursuit steers from (see :attr:`ControllerOptions.heading`)."""
        last, self._last_xy = self._last_xy, np.array(xy)
        if self.options.heading == "yaw" or last is None:
            return yaw
        dx, dy = (xy - last).T
        course = np.arctan2(dy, dx)
        options = self.options
        enough = 0.1 * abs(options.speed_rad_s) * self.geometry.radius * options.control_interval_s
        ahead = np.cos(course - yaw) > 0.0
        return np.asarray(np.where((np.hypot(dx, dy) >= enough) & ahead, course, yaw))

    def _update(self, xy: Array, yaw: Array) -> None:
        options = self.options
        yaw = self.heading(xy, yaw)
        self._progress, _ = self.path.locate(xy, self._progress, self._window())
        to_goal = np.hypot(*(xy - self._goal).T)
        arrived = (self._progress >= self.path.last_segment_start) & (to_goal <= options.goal_tolerance_m)
        self._stopped |= arrived
        target = self.path.point_at(self._progress + options.lookahead_m)
        kappa = self.curvature(xy, yaw, target)
        steering, factor = ackermann(kappa, self.geometry.half_base, self.geometry.half_track)
        moving = ~self._stopped
        self._speed = np.where(moving[:, None], options.speed_rad_s * factor, 0.0)
        self._steering = np.where(moving[:, None], steering, self._steering)

    def _track(self, path_xy: Array) -> tuple[Array, Array]:
        """Progress and signed distance of a recorded path (n, t, 2), located time after time."""
        path_xy = np.asarray(path_xy, dtype=np.float64)
        n, n_t = path_xy.shape[:2]
        progress, signed = np.zeros((n, n_t)), np.zeros((n, n_t))
        current = np.zeros(n)
        for i in range(n_t):
            before = path_xy[:, i - 1] if i else self.path.points[0]  # the rover set off from the start
            moved = np.hypot(*(path_xy[:, i] - before).T)
            step = float(moved[np.isfinite(moved)].max(initial=0.0))
            finite = np.asarray(np.isfinite(path_xy[:, i]).all(axis=1), dtype=bool)
            xy = np.where(finite[:, None], path_xy[:, i], 0.0)
            located, dist = self.path.locate(xy, current, self._window() + 2.0 * step)
            current = np.where(finite, located, current)
            progress[:, i] = np.where(finite, located, np.nan)
            signed[:, i] = np.where(finite, dist, np.nan)
        return progress, signed

    def cross_track_error(self, path_xy: Array) -> Array:
        """Signed distance [m] of each recorded position to the path (start and waypoints), left positive.

        The nearest point is searched along the path in order (as the controller does), so a
        path that closes on itself is measured against the right leg. NaN where the position is.
        """
        return self._track(path_xy)[1]

    def time_to_goal(self, path_xy: Array, times: Array) -> Array:
        """When each sample first came within ``goal_tolerance_m`` of the last waypoint [s].

        A sample that never did gets the last time, the deadline (a censored time: a run that
        misses the goal is not a failed run, and a NaN would count it as one; whether the goal was
        reached is the goal hazard's question). Counted only once the sample's progress has reached
        the last segment (a closed path does not arrive at its start). Between two recorded times
        the rover is taken to move in a straight line, and the crossing of the tolerance circle is
        interpolated on it.
        """
        path_xy = np.asarray(path_xy, dtype=np.float64)
        times = np.asarray(times, dtype=np.float64)
        progress, _ = self._track(path_xy)
        tolerance = self.options.goal_tolerance_m
        rel = path_xy - self._goal
        inside = (np.hypot(rel[..., 0], rel[..., 1]) <= tolerance) & (
            progress >= self.path.last_segment_start
        )
        result = np.full(len(path_xy), times[-1] if times.size else np.nan)
        for k in np.flatnonzero(inside.any(axis=1)):
            i = int(np.argmax(inside[k]))
            if i == 0:
                result[k] = times[0]
                continue
            p0, p1 = rel[k, i - 1], rel[k, i]
            d = p1 - p0
            # |p0 + u d| = tolerance, the first root in [0, 1]
            qa, qb, qc = d @ d, 2.0 * (p0 @ d), p0 @ p0 - tolerance**2
            disc = max(qb * qb - 4.0 * qa * qc, 0.0)
            u = (-qb - math.sqrt(disc)) / (2.0 * qa) if qa > 0.0 else 1.0
            u = min(max(u, 0.0), 1.0)
            result[k] = times[i - 1] + u * (times[i] - times[i - 1])
        return result


# -- the scenario keys ------------------------------------------------------------------------


@dataclass(frozen=True)
class DriveSpec:
    """The checked ``drive``, ``waypoints`` and ``controller`` keys (at most one of the first two set)."""

    segments: tuple[DriveSegment, ...] | None = None
    waypoints: Array | None = None
    controller: ControllerOptions | None = None


def _listed(value: Any) -> bool:
    return (isinstance(value, Sequence) and not isinstance(value, str)) or (
        isinstance(value, np.ndarray) and value.ndim == 1
    )


def _finite(value: Any) -> bool:
    return is_real_number(value) and math.isfinite(value)


def per_wheel_values(value: Any, limit: float) -> Array | None:
    """One number or four (front_left, front_right, rear_left, rear_right), each finite with
    magnitude <= ``limit``, as four numbers; None when ``value`` is not that.

    Examples
    --------
    >>> per_wheel_values(0.3, 1.0).tolist(), per_wheel_values([1, 2], 5.0)
    ([0.3, 0.3, 0.3, 0.3], None)
    """
    items = list(value) if _listed(value) else [value]
    if len(items) in (1, 4) and all(_finite(v) and abs(float(v)) <= limit for v in items):
        return np.broadcast_to(np.asarray(items, dtype=np.float64), (4,)).copy()
    return None


def _per_wheel_text(limit: float) -> str:
    return (
        "one number or four (front_left, front_right, rear_left, rear_right), each finite with "
        f"magnitude <= {limit:g}"
    )


def parse_drive_entries(
    entries: Any, duration_s: float, geometry: Geometry
) -> tuple[tuple[DriveSegment, ...] | None, list[str]]:
    """Check ``[[scenario.drive]]`` and build its segments; every problem (key, value, what is allowed).

    Examples
    --------
    >>> segments, problems = parse_drive_entries(
    ...     [{"duration_s": 5.0, "wheel_speed_rad_s": 0.3}, {"duration_s": 2.0, "turn": "on-spot",
    ...      "yaw_rate_deg_s": 10.0}], 10.0, Geometry())
    >>> [(s.start_s, s.end_s, s.kind) for s in segments], problems
    ([(0.0, 5.0, 'wheels'), (5.0, 7.0, 'on-spot')], [])
    >>> for line in parse_drive_entries([{"duration": 5.0, "wheel_speed_rad_s": 0.3}], 10.0, Geometry())[1]:
    ...     print(line)  # doctest: +ELLIPSIS
    scenario drive[0].duration = 5.0: unknown key (did you mean 'duration_s'?); allowed: duration_s, ...
    scenario drive[0].duration_s: missing (each entry runs for duration_s seconds, a positive number)
    """
    if not _listed(entries) or not entries or not all(isinstance(e, Mapping) for e in entries):
        return None, [
            f"scenario drive = {_short(entries)}: must be a list of tables ([[scenario.drive]] entries) "
            "with duration_s and wheel_speed_rad_s, steering_deg, curvature_1_m or turn = 'on-spot'"
        ]
    problems: list[str] = []
    segments: list[DriveSegment] = []
    start = 0.0
    for i, entry in enumerate(entries):
        where = f"scenario drive[{i}]"
        found: list[str] = []
        for key, value in entry.items():
            if key not in DRIVE_ENTRY_KEYS:
                found.append(
                    f"{where}.{key} = {_short(value)}: unknown key"
                    f"{did_you_mean(str(key), DRIVE_ENTRY_KEYS)}; allowed: {', '.join(DRIVE_ENTRY_KEYS)}"
                )
        duration = entry.get("duration_s")
        if duration is None:
            found.append(
                f"{where}.duration_s: missing (each entry runs for duration_s seconds, a positive number)"
            )
        elif not (_finite(duration) and duration > 0.0):
            found.append(f"{where}.duration_s = {_short(duration)}: must be a positive finite number [s]")
        turn = entry.get("turn")
        on_spot_turn = turn == ON_SPOT
        if turn is not None and not on_spot_turn:
            found.append(f"{where}.turn = {_short(turn)}: must be {ON_SPOT!r} (a turn on the spot) or absent")
        speed = steering = None
        curvature = yaw_rate = None
        if "wheel_speed_rad_s" in entry:
            speed = per_wheel_values(entry["wheel_speed_rad_s"], MAX_WHEEL_SPEED)
            if speed is None:
                found.append(
                    f"{where}.wheel_speed_rad_s = {_short(entry['wheel_speed_rad_s'])}: must be "
                    + _per_wheel_text(MAX_WHEEL_SPEED)
                )
        if "steering_deg" in entry:
            steering = per_wheel_values(entry["steering_deg"], MAX_STEERING_DEG)
            if steering is None:
                found.append(
                    f"{where}.steering_deg = {_short(entry['steering_deg'])}: must be "
                    + _per_wheel_text(MAX_STEERING_DEG)
                )
        if "curvature_1_m" in entry:
            curvature = entry["curvature_1_m"]
            limit = float(
                np.min(max_curvature(math.radians(MAX_STEERING_DEG), geometry.half_base, geometry.half_track))
            )
            if not (_finite(curvature) and abs(curvature) <= limit):
                found.append(
                    f"{where}.curvature_1_m = {_short(curvature)}: must be a finite number [1/m], left "
                    f"positive, of magnitude <= {limit:.4g} (no wheel beyond {MAX_STEERING_DEG:g} deg)"
                )
                curvature = None
            else:
                curvature = float(curvature)
        if "yaw_rate_deg_s" in entry:
            yaw_rate = entry["yaw_rate_deg_s"]
            if not _finite(yaw_rate):
                found.append(
                    f"{where}.yaw_rate_deg_s = {_short(yaw_rate)}: must be a finite number [deg/s], "
                    "left positive"
                )
                yaw_rate = None
            else:
                yaw_rate = float(yaw_rate)
        # which way of steering, and what it needs
        if on_spot_turn:
            for key in ("steering_deg", "curvature_1_m"):
                if key in entry:
                    found.append(
                        f"{where}.{key} = {_short(entry[key])}: not with turn = {ON_SPOT!r} (the turn on the "
                        "spot sets every wheel's steering)"
                    )
            given = [k for k in ("yaw_rate_deg_s", "wheel_speed_rad_s") if k in entry]
            if len(given) != 1:
                found.append(
                    f"{where}.turn = {ON_SPOT!r}: needs exactly one of yaw_rate_deg_s (the body's turn rate, "
                    "left positive) or wheel_speed_rad_s (one number, every wheel's speed, positive turning "
                    f"left); got {', '.join(given) or 'neither'}"
                )
            elif (
                speed is not None
                and _listed(entry["wheel_speed_rad_s"])
                and len(entry["wheel_speed_rad_s"]) != 1
            ):
                found.append(
                    f"{where}.wheel_speed_rad_s = {_short(entry['wheel_speed_rad_s'])}: a turn on the spot "
                    "takes one number (every wheel's speed, positive turning left)"
                )
        else:
            if "yaw_rate_deg_s" in entry:
                found.append(
                    f"{where}.yaw_rate_deg_s = {_short(entry['yaw_rate_deg_s'])}: only with "
                    f"turn = {ON_SPOT!r}"
                )
            if "curvature_1_m" in entry and "steering_deg" in entry:
                found.append(
                    f"{where}.steering_deg = {_short(entry['steering_deg'])}: not with curvature_1_m (an arc "
                    "steers every wheel by the vehicle's geometry); give one of them"
                )
            if "wheel_speed_rad_s" not in entry:
                found.append(
                    f"{where}.wheel_speed_rad_s: missing (one number or four [rad/s]; 0 stands the rover "
                    "still)"
                )
            elif (
                "curvature_1_m" in entry
                and _listed(entry["wheel_speed_rad_s"])
                and len(entry["wheel_speed_rad_s"]) != 1
            ):
                found.append(
                    f"{where}.wheel_speed_rad_s = {_short(entry['wheel_speed_rad_s'])}: an arc "
                    "(curvature_1_m) takes one number, the body centre's wheel speed (each wheel's follows "
                    "from the geometry)"
                )
        problems += found
        end = start + (float(duration) if _finite(duration) and duration > 0.0 else math.nan)
        if not found:
            segments.append(
                DriveSegment(
                    start_s=start,
                    end_s=end,
                    wheel_speed_rad_s=speed if speed is not None else np.zeros(4),
                    steering_deg=steering if steering is not None else np.zeros(4),
                    curvature_1_m=curvature,
                    on_spot=on_spot_turn,
                    yaw_rate_deg_s=yaw_rate,
                )
            )
        start = end
    if (
        math.isfinite(start)
        and math.isfinite(duration_s)
        and start > duration_s * (1.0 + 1e-9) + TIME_TOLERANCE_S
    ):
        problems.append(
            f"scenario drive = {_short(entries)}: its durations add up to {start:g} s, more than "
            f"duration_s = {duration_s:g} (they may add up to less: the rover then stands still until "
            "the end)"
        )
    if on_spot_steering_problem := _on_spot_limit(entries, geometry):
        problems.append(on_spot_steering_problem)
    return (tuple(segments) if not problems else None), problems


def _on_spot_limit(entries: Sequence[Any], geometry: Geometry) -> str:
    if not any(isinstance(e, Mapping) and e.get("turn") == ON_SPOT for e in entries):
        return ""
    angle = float(
        np.max(np.degrees(np.arctan(np.asarray(geometry.half_base) / np.asarray(geometry.half_track))))
    )
    if angle <= MAX_STEERING_DEG:
        return ""
    return (
        f"scenario drive = {_short(entries)}: a turn on the spot needs the wheels steered "
        f"{angle:.2f} deg (atan(wheelbase / track)), beyond the {MAX_STEERING_DEG:g} deg limit"
    )


def parse_waypoints(value: Any, start: tuple[float, float]) -> tuple[Array | None, list[str]]:
    """Check ``waypoints = [[x, y], ...]`` (world frame [m], at least one, leading away from ``start``).

    Examples
    --------
    >>> parse_waypoints([[1.0, 0.0], [1.0, "a"]], (0.0, 0.0))[1]
    ["scenario waypoints[1] = [1.0, 'a']: must be [x, y], two finite numbers [m] (world frame)"]
    """
    if not _listed(value) or len(value) == 0:
        return None, [
            f"scenario waypoints = {_short(value)}: must be a list of at least one [x, y] point [m] "
            "(world frame)"
        ]
    problems = []
    for i, point in enumerate(value):
        if not (_listed(point) and len(point) == 2 and all(_finite(v) for v in point)):
            problems.append(
                f"scenario waypoints[{i}] = {_short(point)}: must be [x, y], two finite numbers [m] "
                "(world frame)"
            )
    if problems:
        return None, problems
    points = np.asarray(value, dtype=np.float64).reshape(-1, 2)
    if np.all(points == np.asarray(start)):
        return None, [
            f"scenario waypoints = {_short(value)}: every waypoint is the start {list(start)}; the path must "
            "lead away from it"
        ]
    return points, []


def parse_controller(value: Any, duration_s: float) -> tuple[ControllerOptions | None, list[str]]:
    """Check ``controller = {...}`` (absent keys take :data:`CONTROLLER_DEFAULTS`).

    Examples
    --------
    >>> parse_controller({"lookahead_m": 0.5}, 60.0)[0].lookahead_m
    0.5
    >>> for line in parse_controller({"max_steering_deg": 95, "speed": 1}, 60.0)[1]:
    ...     print(line)  # doctest: +ELLIPSIS
    scenario controller.speed = 1: unknown key (did you mean 'speed_rad_s'?); allowed: lookahead_m, ...
    scenario controller.max_steering_deg = 95: must be a number in (0, 89] [deg]
    """
    if value is None:
        return ControllerOptions(), []
    if not isinstance(value, Mapping):
        return None, [
            f"scenario controller = {_short(value)}: must be a table with any of "
            f"{', '.join(CONTROLLER_DEFAULTS)}"
        ]
    problems = [
        f"scenario controller.{key} = {_short(v)}: unknown key{did_you_mean(str(key), CONTROLLER_DEFAULTS)}; "
        f"allowed: {', '.join(CONTROLLER_DEFAULTS)}"
        for key, v in value.items()
        if key not in CONTROLLER_DEFAULTS
    ]
    limits = {
        "lookahead_m": (math.inf, "m"),
        "speed_rad_s": (MAX_WHEEL_SPEED, "rad/s"),
        "max_steering_deg": (MAX_STEERING_DEG, "deg"),
        "goal_tolerance_m": (math.inf, "m"),
        "control_interval_s": (duration_s if math.isfinite(duration_s) else math.inf, "s"),
    }
    values: dict[str, Any] = {}
    heading = value.get("heading", CONTROLLER_DEFAULTS["heading"])
    if heading in HEADINGS:
        values["heading"] = heading
    else:
        problems.append(
            f"scenario controller.heading = {_short(heading)}: must be one of {', '.join(HEADINGS)}"
            f"{did_you_mean(str(heading), HEADINGS)}"
        )
    for key, default in CONTROLLER_DEFAULTS.items():
        if key == "heading":
            continue
        v = value.get(key, default)
        high, units = limits[key]
        if not (_finite(v) and 0.0 < v <= high):
            allowed = "a positive finite number" if math.isinf(high) else f"a number in (0, {high:g}]"
            extra = " (at most duration_s)" if key == "control_interval_s" else ""
            problems.append(f"scenario controller.{key} = {_short(v)}: must be {allowed} [{units}]{extra}")
        else:
            values[key] = float(v)
    if problems:
        return None, problems
    return ControllerOptions(**values), []


def parse_drive_keys(
    resolved: Mapping[str, Any],
    duration_s: float,
    vehicle: Vehicle | None,
    start: tuple[float, float],
    defaults: Mapping[str, Any],
) -> tuple[DriveSpec, list[str]]:
    """The scenario's ``drive``, ``waypoints`` and ``controller`` keys, checked with the constant ones.

    ``drive``, ``waypoints`` and a constant ``wheel_speed_rad_s``/``steering_deg`` other than their
    ``defaults`` exclude each other; ``controller`` needs ``waypoints``.
    """
    geometry = Geometry.from_vehicle(vehicle or Vehicle())
    problems: list[str] = []
    drive, waypoints_value, controller_value = (resolved.get(k) for k in ("drive", "waypoints", "controller"))
    constant = [
        k
        for k in ("wheel_speed_rad_s", "steering_deg")
        if k in resolved and not _same_command(resolved[k], defaults.get(k))
    ]
    given = [k for k, v in (("drive", drive), ("waypoints", waypoints_value)) if v is not None]
    if given and (len(given) > 1 or constant):
        both = given + constant
        problems.append(
            f"scenario {both[0]} = {_short(resolved[both[0]])}: {', '.join(both)} are set; the wheels take "
            "one kind of command: drive ([[scenario.drive]] timed commands), waypoints (followed by the "
            "controller) or the constant wheel_speed_rad_s/steering_deg (for a drive plan, put the "
            "speed and steering in its entries; with waypoints, controller.speed_rad_s)"
        )
    if controller_value is not None and waypoints_value is None:
        problems.append(
            f"scenario controller = {_short(controller_value)}: only with waypoints (the controller "
            "follows them)"
        )
    segments = points = controller = None
    if drive is not None:
        segments, found = parse_drive_entries(drive, duration_s, geometry)
        problems += found
    if waypoints_value is not None:
        points, found = parse_waypoints(waypoints_value, start)
        problems += found
        controller, found = parse_controller(controller_value, duration_s)
        problems += found
    return DriveSpec(segments, points, controller), problems


def _same_command(value: Any, default: Any) -> bool:
    """Whether a constant command equals its default (one number or four)."""
    a, b = per_wheel_values(value, math.inf), per_wheel_values(default, math.inf)
    return a is not None and b is not None and bool(np.array_equal(a, b))


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
