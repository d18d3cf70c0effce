"""Drive plans and waypoint following (uqmob_numpy_rover.drive_plan), checked without a rover backend.

The commands are driven on an independent kinematic model written here: a rigid body whose wheels
roll without slip, its velocity the least-squares fit of the four wheels' commanded velocities.
The steering geometry is checked by vector algebra about the turn centre.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uqmob.errors import ScenarioError
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.drive_plan import (
    ControllerOptions,
    DriveCommands,
    Geometry,
    Polyline,
    WaypointFollower,
    ackermann,
    kinematic_arc_end,
    max_curvature,
    on_spot,
)
from uqmob_numpy_rover.scenario import parse_scenario
from uqmob_numpy_rover.vehicle import Vehicle, mass_properties

HALF_BASE, HALF_TRACK, RADIUS = 0.165, 0.12, 0.055


def scenario(**keys: Any):
    return parse_scenario(NumpyRover().resolve_scenario(keys))


# -- an independent kinematic rover -------------------------------------------------------------


def wheel_xy(half_base: float = HALF_BASE, half_track: float = HALF_TRACK) -> np.ndarray:
    """Wheel centres in the body frame from the vehicle's own mass properties (4, 2)."""
    offsets = mass_properties(Vehicle(wheelbase=2 * half_base, track=2 * half_track), 1).wheel_offsets[0]
    return offsets[:, :2]


def body_velocity(speed: np.ndarray, steering: np.ndarray, xy: np.ndarray, radius: float) -> np.ndarray:
    """(vx, vy, yaw rate) in the body frame, shape (n, 3): least squares over the wheels' velocities."""
    rows = np.zeros((8, 3))
    rows[0::2, 0] = 1.0
    rows[0::2, 2] = -xy[:, 1]
    rows[1::2, 1] = 1.0
    rows[1::2, 2] = xy[:, 0]
    wheel = np.empty((len(speed), 8))
    wheel[:, 0::2] = speed * radius * np.cos(steering)
    wheel[:, 1::2] = speed * radius * np.sin(steering)
    return wheel @ np.linalg.pinv(rows).T


def drive(
    commands: DriveCommands, xy0: np.ndarray, yaw0: np.ndarray, duration: float, dt: float, crab: float = 0.0
):
    """The kinematic rover under ``commands`` (exact per step): times, xy (n, t, 2), yaw, steering."""
    xy, yaw = np.array(xy0, dtype=float), np.array(yaw0, dtype=float)
    wheels = wheel_xy()
    steps = round(duration / dt)
    path, yaws, steering_seen = [xy.copy()], [yaw.copy()], []
    for i in range(steps):
        t = i * dt
        position = np.column_stack([xy, np.zeros(len(xy))])
        speed, steering = commands.at(t, position, yaw)
        steering_seen.append(np.array(steering))
        v = body_velocity(np.asarray(speed), np.asarray(steering), wheels, RADIUS)
        # a side slope's drift, kinematically: the body travels at ``crab`` [rad] from where the wheels roll
        v[:, :2] = v[:, :2] @ np.array([[math.cos(crab), math.sin(crab)], [-math.sin(crab), math.cos(crab)]])
        # the exact motion at a constant body velocity over the step (a circular arc)
        turn = v[:, 2] * dt
        along, across = dt * np.sinc(turn / np.pi), dt * 0.5 * turn * np.sinc(turn / (2 * np.pi)) ** 2
        dx, dy = along * v[:, 0] - across * v[:, 1], across * v[:, 0] + along * v[:, 1]
        xy = xy + np.column_stack([dx * np.cos(yaw) - dy * np.sin(yaw), dx * np.sin(yaw) + dy * np.cos(yaw)])
        yaw = yaw + turn
        path.append(xy.copy())
        yaws.append(yaw.copy())
    return np.arange(steps + 1) * dt, np.stack(path, axis=1), np.stack(yaws, axis=1), np.array(steering_seen)


# -- scenario keys --------------------------------------------------------------------------------


def test_every_problem_of_the_drive_keys_is_reported_at_once() -> None:
    with pytest.raises(ScenarioError) as info:
        scenario(
            duration_s=10.0,
            drive=[
                {"duration_s": -1.0, "wheel_speed_rad_s": [0.3, 0.3]},
                {"duration": 2.0, "wheel_speed_rad_s": 0.3},
                {"duration_s": 2.0, "turn": "on-spot", "steering_deg": 10.0},
                {"duration_s": 2.0, "turn": "spin", "wheel_speed_rad_s": 0.3},
                {"duration_s": 2.0, "wheel_speed_rad_s": 0.3, "curvature_1_m": 50.0},
                {"duration_s": 2.0, "wheel_speed_rad_s": 0.3, "steering_deg": 95.0},
            ],
            controller={"lookahead_m": 0.5},
        )
    message = str(info.value)
    for fragment in (
        "scenario drive[0].duration_s = -1.0: must be a positive finite number",
        "scenario drive[0].wheel_speed_rad_s = [0.3, 0.3]: must be one number or four",
        "scenario drive[1].duration = 2.0: unknown key (did you mean 'duration_s'?)",
        "scenario drive[1].duration_s: missing",
        "scenario drive[2].steering_deg = 10.0: not with turn = 'on-spot'",
        "scenario drive[2].turn = 'on-spot': needs exactly one of yaw_rate_deg_s",
        "scenario drive[3].turn = 'spin': must be 'on-spot'",
        "scenario drive[4].curvature_1_m = 50.0: must be a finite number [1/m], left positive, of magnitude",
        "scenario drive[5].steering_deg = 95.0: must be one number or four",
        "scenario controller = {'lookahead_m': 0.5}: only with waypoints",
    ):
        assert fragment in message, fragment


def test_waypoint_and_controller_problems_come_with_the_other_keys_problems() -> None:
    with pytest.raises(ScenarioError) as info:
        scenario(
            slope_deg=60.0,
            waypoints=[[1.0, 0.0], [2.0], [1.0, math.inf]],
            controller={"lookahed_m": 0.5, "max_steering_deg": 90.0, "control_interval_s": 0.0},
        )
    message = str(info.value)
    for fragment in (
        "scenario slope_deg = 60.0",
        "scenario waypoints[1] = [2.0]: must be [x, y], two finite numbers [m]",
        "scenario waypoints[2] = [1.0, inf]",
        "scenario controller.lookahed_m = 0.5: unknown key (did you mean 'lookahead_m'?)",
        "scenario controller.max_steering_deg = 90.0: must be a number in (0, 89] [deg]",
        "scenario controller.control_interval_s = 0.0: must be a number in (0, 60] [s]",
    ):
        assert fragment in message, fragment
    with pytest.raises(ScenarioError, match=r"scenario waypoints = \[\]: must be a list of at least one"):
        scenario(waypoints=[])
    with pytest.raises(ScenarioError, match="every waypoint is the start"):
        scenario(waypoints=[[0.0, 0.0]])


@pytest.mark.parametrize(
    ("keys", "named"),
    [
        (
            {"drive": [{"duration_s": 1.0, "wheel_speed_rad_s": 0.3}], "waypoints": [[1.0, 0.0]]},
            "drive, waypoints",
        ),
        ({"waypoints": [[1.0, 0.0]], "wheel_speed_rad_s": 0.5}, "waypoints, wheel_speed_rad_s"),
        (
            {"drive": [{"duration_s": 1.0, "wheel_speed_rad_s": 0.3}], "steering_deg": 5.0},
            "drive, steering_deg",
        ),
    ],
)
def test_drive_waypoints_and_the_constant_command_exclude_each_other(
    keys: dict[str, Any], named: str
) -> None:
    with pytest.raises(ScenarioError, match=f"{named} are set; the wheels take one kind of command") as info:
        scenario(**keys)
    assert str(info.value).count("one kind of command") == 1


def test_defaults_of_the_constant_command_do_not_count_as_set() -> None:
    sc = scenario(waypoints=[[1.0, 0.0]], wheel_speed_rad_s=0.3, steering_deg=[0.0] * 4)
    assert sc.controller == ControllerOptions()
    assert not sc.commands().constant
    assert scenario().commands().constant


def test_a_plan_shorter_than_the_run_ends_with_the_rover_stopped_and_a_longer_one_is_refused() -> None:
    sc = scenario(duration_s=10.0, drive=[{"duration_s": 4.0, "wheel_speed_rad_s": 0.3, "steering_deg": 5.0}])
    commands = sc.commands()
    speed, steering = commands.at(6.0, np.zeros((2, 3)), np.zeros(2))
    assert np.all(speed == 0.0) and np.allclose(steering, math.radians(5.0))
    with pytest.raises(ScenarioError, match="its durations add up to 12 s, more than duration_s = 10"):
        scenario(duration_s=10.0, drive=[{"duration_s": 6.0, "wheel_speed_rad_s": 0.3}] * 2)


# -- drive plans ----------------------------------------------------------------------------------


def test_segments_change_at_their_boundaries_on_the_step_grid() -> None:
    sc = scenario(
        duration_s=10.0,
        drive=[
            {"duration_s": 2.5, "wheel_speed_rad_s": 0.3},
            {"duration_s": 1.25, "wheel_speed_rad_s": [0.1, 0.2, 0.3, 0.4], "steering_deg": [1, 2, 3, 4]},
            {"duration_s": 5.0, "turn": "on-spot", "yaw_rate_deg_s": -5.0},
        ],
    )
    commands = sc.commands()
    assert commands.update_interval_s == 1.25
    one = np.zeros((1, 3)), np.zeros(1)
    dt = 0.02
    changed = [round(i * dt, 9) for i in range(501) if commands.changes_at(i * dt, dt)]
    assert changed == [0.0, 2.5, 3.76, 8.76]  # 3.75 and 8.75 fall between steps: the next step applies them
    assert commands.at(2.5 - 1e-6, *one)[0].tolist() == [[0.3] * 4]
    assert commands.at(2.5, *one)[0].tolist() == [[0.1, 0.2, 0.3, 0.4]]
    assert np.allclose(np.rad2deg(commands.at(3.0, *one)[1]), [[1, 2, 3, 4]])
    speed, steering = commands.at(5.0, *one)
    assert np.allclose(np.rad2deg(np.abs(steering)), math.degrees(math.atan(HALF_BASE / HALF_TRACK)))
    assert speed[0, 0] > 0 > speed[0, 1]  # turning right: left wheels forward
    assert np.all(commands.at(9.0, *one)[0] == 0.0)


def test_an_arc_of_the_plan_drives_the_kinematic_rover_along_the_kinematic_arc() -> None:
    kappa, omega, duration = 1.5, 1.0, 20.0
    sc = scenario(
        duration_s=duration,
        drive=[{"duration_s": duration, "wheel_speed_rad_s": omega, "curvature_1_m": kappa}],
    )
    _, path, yaw, _ = drive(sc.commands(), np.zeros((1, 2)), np.zeros(1), duration, 0.01)
    x, y, psi = kinematic_arc_end(omega, RADIUS, kappa, duration)
    assert path[0, -1].tolist() == pytest.approx([x, y], abs=1e-9)
    assert yaw[0, -1] == pytest.approx(psi, abs=1e-9)


def test_turn_on_the_spot_turns_the_kinematic_rover_in_place_at_the_commanded_rate() -> None:
    sc = scenario(duration_s=10.0, drive=[{"duration_s": 9.0, "turn": "on-spot", "yaw_rate_deg_s": 10.0}])
    _, path, yaw, _ = drive(sc.commands(), np.array([[0.2, -0.1]]), np.array([0.3]), 10.0, 0.05)
    assert np.abs(path[0] - [0.2, -0.1]).max() < 1e-12
    assert yaw[0, -1] - 0.3 == pytest.approx(math.radians(90.0), abs=1e-12)
    by_speed = scenario(
        duration_s=1.0, drive=[{"duration_s": 1.0, "turn": "on-spot", "wheel_speed_rad_s": 0.3}]
    )
    speed = by_speed.commands().at(0.0, np.zeros((1, 3)), np.zeros(1))[0]
    assert speed.tolist() == [[-0.3, 0.3, -0.3, 0.3]]


def test_per_sample_geometry_gives_each_sample_its_own_steering() -> None:
    sc = scenario(duration_s=1.0, drive=[{"duration_s": 1.0, "turn": "on-spot", "yaw_rate_deg_s": 10.0}])
    vehicle = Vehicle(wheelbase=np.array([0.33, 0.24]), track=np.array([0.24, 0.24]))
    steering = sc.commands(vehicle).at(0.0, np.zeros((2, 3)), np.zeros(2))[1]
    assert np.rad2deg(steering[:, 1]).tolist() == pytest.approx([math.degrees(math.atan(0.33 / 0.24)), 45.0])


# -- steering geometry, by vector algebra ---------------------------------------------------------


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def test_on_spot_axles_pass_through_the_body_centre_and_the_rover_only_rotates() -> None:
    for half_base, half_track in ((HALF_BASE, HALF_TRACK), (0.3, 0.1), (0.1, 0.3)):
        speed, steering = on_spot(0.2, half_base, half_track, RADIUS)
        xy = wheel_xy(half_base, half_track)
        axle = np.stack([-np.sin(steering), np.cos(steering)], axis=-1)
        assert np.abs(cross2(xy, axle)).max() < 1e-15  # the axle's line contains the body centre
        assert np.abs(steering).max() < math.radians(89.0)
        velocity = body_velocity(speed[None], steering[None], xy, RADIUS)[0]
        assert velocity == pytest.approx([0.0, 0.0, 0.2], abs=1e-12)
        rolling = speed[:, None] * RADIUS * np.stack([np.cos(steering), np.sin(steering)], axis=-1)
        assert rolling == pytest.approx(0.2 * np.stack([-xy[:, 1], xy[:, 0]], axis=-1), abs=1e-15)


def test_ackermann_wheels_roll_perpendicular_to_the_radius_from_the_turn_centre() -> None:
    rng = np.random.default_rng(3)
    for kappa in [*rng.uniform(-4.0, 4.0, 20), 0.0, 1e-6, -7.5, 7.5]:
        steering, factor = ackermann(kappa, HALF_BASE, HALF_TRACK)
        xy = wheel_xy()
        v_centre = 0.04
        yaw_rate = v_centre * kappa
        # rigid rotation about the centre (0, 1/kappa): v = (v_c, 0) + yaw_rate z x r
        velocity = np.array([v_centre, 0.0]) + yaw_rate * np.stack([-xy[:, 1], xy[:, 0]], axis=-1)
        axle = np.stack([-np.sin(steering), np.cos(steering)], axis=-1)
        forward = np.stack([np.cos(steering), np.sin(steering)], axis=-1)
        assert np.abs(np.sum(velocity * axle, axis=-1)).max() < 1e-15
        assert np.sum(velocity * forward, axis=-1) == pytest.approx(v_centre * factor, abs=1e-15)
        if kappa > 0:  # a left turn: the front wheels steer left, the inner one most
            assert steering[0] >= steering[1] > 0 > steering[3] >= steering[2]


def test_max_curvature_puts_the_inner_wheels_exactly_at_the_steering_limit() -> None:
    for limit_deg in (5.0, 30.0, 60.0, 89.0):
        kappa = float(max_curvature(math.radians(limit_deg), HALF_BASE, HALF_TRACK))
        for sign in (1.0, -1.0):
            steering = ackermann(sign * kappa, HALF_BASE, HALF_TRACK)[0]
            assert np.rad2deg(np.abs(steering)).max() == pytest.approx(limit_deg, rel=1e-12)


def test_kinematic_arc_end_against_hand_geometry() -> None:
    # a left quarter circle of radius 0.5 m at r w (1 - s) = 0.055 * 2 * 0.8 = 0.088 m/s: pi / 4 m of arc
    x, y, yaw = kinematic_arc_end(2.0, 0.055, 2.0, 0.25 * math.pi / 0.088, slip_ratio=0.2)
    assert (x, y, yaw) == pytest.approx((0.5, 0.5, 0.5 * math.pi), abs=1e-12)
    # a right half circle of radius 0.25 m from (1, 2) heading +y: ends at (1.5, 2), heading -y
    v = 0.3 * 0.055
    x, y, yaw = kinematic_arc_end(0.3, 0.055, -4.0, math.pi * 0.25 / v, start=(1.0, 2.0, 0.5 * math.pi))
    assert (x, y, yaw) == pytest.approx((1.5, 2.0, -0.5 * math.pi), abs=1e-12)
    # straight, with full slip: no headway
    assert kinematic_arc_end(0.3, 0.055, 0.0, 10.0, slip_ratio=1.0) == (0.0, 0.0, 0.0)
    x, y, _ = kinematic_arc_end(1.0, 0.05, 0.0, 4.0, start=(0.0, 0.0, math.radians(30.0)))
    assert (x, y) == pytest.approx((0.2 * math.cos(math.radians(30.0)), 0.1), abs=1e-15)


# -- waypoint following on the kinematic rover -----------------------------------------------------


SQUARE = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
ZIGZAG = np.array([[0.8, 0.3], [1.6, -0.3], [2.4, 0.3], [3.2, 0.0]])


# the square's corners need a turning radius near the look-ahead: 45 deg gives 0.29 m (30 deg: 0.41 m)
@pytest.mark.parametrize(
    ("waypoints", "max_steering"), [(SQUARE, 45.0), (ZIGZAG, 30.0)], ids=["square", "zig-zag"]
)
def test_the_controller_follows_waypoints_and_stops_inside_the_goal_tolerance(
    waypoints: np.ndarray, max_steering: float
) -> None:
    options = ControllerOptions(
        speed_rad_s=1.0, lookahead_m=0.25, max_steering_deg=max_steering, goal_tolerance_m=0.05
    )
    follower = WaypointFollower(waypoints, options, Geometry())
    start_xy = np.array([[0.0, 0.0], [0.0, 0.05], [0.0, -0.05]])  # three samples, two off the path
    start_yaw = np.array([0.0, -0.2, 0.3])
    dt, duration = 0.05, 120.0  # the kinematic steps are exact: only the commands' hold matters
    times, path, _, steering = drive(follower, start_xy, start_yaw, duration, dt)

    assert np.rad2deg(np.abs(steering)).max() <= max_steering + 1e-9
    assert np.rad2deg(np.abs(steering)).max() > max_steering - 1e-9  # the corners need the limit
    # every waypoint is passed close by (pure pursuit cuts corners by a fraction of the look-ahead)
    for point in waypoints[:-1]:
        assert np.hypot(*(path - point).T).min(axis=0).max() < 0.08
    goal = waypoints[-1]
    end_distance = np.hypot(*(path[:, -1] - goal).T)
    assert end_distance.max() <= options.goal_tolerance_m
    # stopped: no motion over the last ten seconds
    assert np.abs(path[:, -1] - path[:, -200]).max() == 0.0
    # the cross-track error stays bounded, measured on the outputs every 0.5 s
    every = 10
    error = follower.cross_track_error(path[:, ::every])
    assert np.abs(error).max() < 0.12
    assert np.abs(error[:, -1]).max() <= options.goal_tolerance_m
    # time to goal: when the kinematic rover first came within the tolerance after the last corner
    reached = follower.time_to_goal(path[:, ::every], times[::every])
    distance = np.linalg.norm(path - goal, axis=-1)
    for k in range(len(path)):
        inside = np.flatnonzero((distance[k] <= options.goal_tolerance_m) & (times > 10.0))  # left the start
        assert reached[k] == pytest.approx(times[inside[0]], abs=dt)
    # the controller stops at the first control instant after that
    moving = np.hypot(*np.diff(path, axis=1).T).T > 0
    last_move = np.array([times[1:][m].max() for m in moving])
    assert np.all((last_move - reached > 0) & (last_move - reached <= options.control_interval_s + dt))


def test_cross_track_error_is_signed_left_positive_and_follows_a_closed_path_in_order() -> None:
    follower = WaypointFollower(SQUARE, ControllerOptions(), Geometry())
    # along the first leg 3 cm left, then the right of the second leg, then near the start at the end
    path = np.array([[[0.5, 0.03], [1.02, 0.5], [0.5, 1.1], [-0.04, 0.5], [0.01, 0.02]]])
    assert follower.cross_track_error(path)[0].tolist() == pytest.approx([0.03, -0.02, -0.1, -0.04, 0.01])
    # a closed path does not arrive where it starts: 1 cm from the start (and goal) is not there yet,
    # so its time to goal is the deadline (censored), not the first time
    near_start = np.array([[[0.01, 0.0], [0.012, 0.0]]])
    assert follower.time_to_goal(near_start, np.array([0.0, 7.5])).tolist() == [7.5]
    # a waypoint path whose last segment lies beyond the search window: positions near the first
    # segment are located on it, not on the last segment's backward extension
    bent = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.2], [3.0, 0.2]]))
    progress, signed = bent.locate(np.array([[0.3, 0.19]]), np.zeros(1), 1.0)
    assert progress.tolist() == pytest.approx([0.3]) and signed.tolist() == pytest.approx([0.19])
    # an outside corner: the distance to the vertex, on the outside's side
    line = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    progress, signed = line.locate(np.array([[1.03, -0.04]]), np.array([0.9]), 1.0)
    assert signed.tolist() == pytest.approx([-0.05]) and progress.tolist() == pytest.approx([1.0])


def test_the_follower_starts_afresh_when_time_goes_back_and_holds_between_updates() -> None:
    follower = WaypointFollower(np.array([[1.0, 0.0]]), ControllerOptions(), Geometry())
    left = np.array([[0.0, 0.1, 0.0]])
    first = np.array(follower.at(0.0, left, np.zeros(1))[1])
    held = follower.at(0.3, np.array([[0.0, -0.1, 0.0]]), np.zeros(1))[1]  # between updates: held
    assert np.array_equal(held, first)
    assert follower.changes_at(0.5, 0.02) and not follower.changes_at(0.52, 0.02)
    follower.at(0.5, np.array([[0.98, 0.0, 0.0]]), np.zeros(1))  # at the goal: stops
    assert np.all(follower.at(1.0, left, np.zeros(1))[0] == 0.0)  # and stays stopped
    again = follower.at(0.0, left, np.zeros(1))  # a new run
    assert np.array_equal(again[1], first) and np.all(again[0] > 0)
    with pytest.raises(ValueError, match="read-only"):
        again[0][0, 0] = 1.0


@pytest.mark.parametrize("heading", ["course", "yaw"])
def test_a_crabbing_rover_holds_the_path_on_its_course_and_settles_aside_of_it_on_its_yaw(
    heading: str,
) -> None:
    beta, lookahead = math.radians(-20.0), 0.3  # travelling 20 deg to the right of its heading
    options = ControllerOptions(speed_rad_s=1.0, lookahead_m=lookahead, heading=heading)
    follower = WaypointFollower(np.array([[3.0, 0.0]]), options, Geometry())
    times, path, yaw, _ = drive(follower, np.zeros((1, 2)), np.zeros(1), 45.0, 0.05, crab=beta)
    error = follower.cross_track_error(path)[0]
    steady = times > 30.0
    # the pure-pursuit fixed point on the yaw: heading -beta points at the target lookahead ahead
    expected = 0.0 if heading == "course" else lookahead * math.tan(beta)
    assert np.abs(error[steady] - expected).max() < 2e-3
    assert np.abs(yaw[0, steady] + beta).max() < 0.01  # either way the body turns to hold its course


def test_the_follower_limits_each_sample_by_its_own_geometry() -> None:
    sc = scenario(waypoints=[[0.0, 1.0]], controller={"max_steering_deg": 20.0})  # a target to the left
    vehicle = Vehicle(wheelbase=np.array([0.33, 0.5]), track=np.array([0.24, 0.3]))
    speed, steering = sc.commands(vehicle).at(0.0, np.zeros((2, 3)), np.zeros(2))
    assert speed.shape == steering.shape == (2, 4)
    assert np.rad2deg(np.abs(steering)).max(axis=1) == pytest.approx([20.0, 20.0])  # both at the limit
    for k, (base, track) in enumerate(((0.33, 0.24), (0.5, 0.3))):
        kappa = float(max_curvature(math.radians(20.0), base / 2, track / 2))
        assert steering[k] == pytest.approx(ackermann(kappa, base / 2, track / 2)[0])
