"""Frames and force application of bullet-rover: known loads move the multibody the expected way.

Gravity is off and no soil acts, so the only loads are the ones a test applies through the
backend's own helpers (:func:`uqmob_bullet_rover.coupling.apply_wheel_loads`); the expected motion
follows from Newton-Euler for the rigid rover over a few steps.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uqmob_bullet_rover.client import fresh_world, import_pybullet
from uqmob_bullet_rover.coupling import apply_wheel_loads, read_body, read_wheels
from uqmob_bullet_rover.frames import to_frame, to_world, wheel_frames
from uqmob_bullet_rover.multibody import RoverBody, build_rover, set_wheel_speeds
from uqmob_numpy_rover.dynamics import RoverState, wheel_geometry
from uqmob_numpy_rover.frames import Slope
from uqmob_numpy_rover.vehicle import Vehicle, mass_properties

DT = 1e-3
STEPS = 20
VEHICLE = Vehicle()
SLOPE = Slope(slope_deg=30.0, heading_deg=20.0)


@pytest.fixture
def p():
    return import_pybullet()


def _rover(p, steering=(0.0, 0.0, 0.0, 0.0), lock_wheels=True) -> RoverBody:
    client = fresh_world((0.0, 0.0, 0.0), DT)
    rover = build_rover(p, client, VEHICLE, steering=steering, rotation=SLOPE.initial_attitude())
    # A velocity motor at zero speed locks the wheels: the rover is then one rigid body.
    set_wheel_speeds(p, rover, 0.0)
    if not lock_wheels:
        p.setJointMotorControlArray(
            rover.body, list(rover.wheel_links), p.VELOCITY_CONTROL, forces=[0.0] * 4, physicsClientId=client
        )
    return rover


def _push(p, rover: RoverBody, forces, torques, steps: int = STEPS):
    for _ in range(steps):
        body = read_body(p, rover)
        wheels = read_wheels(p, rover, body.rotation, SLOPE.normal, VEHICLE.wheel_radius)
        apply_wheel_loads(p, rover, wheels, forces, torques)
        p.stepSimulation(physicsClientId=rover.client)
    return read_body(p, rover)


def test_wheel_frames_are_numpy_rovers() -> None:
    """Both backends hand the soil model the same wheel frames, for a tilted, steered rover."""
    rotation = Rotation.from_euler("zyx", [25.0, -7.0, 12.0], degrees=True).as_matrix()
    steering = np.deg2rad([10.0, 10.0, -5.0, 0.0])
    state = RoverState(np.zeros((1, 3)), rotation[None], np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 4)))
    offsets = mass_properties(VEHICLE, 1).wheel_offsets
    geo = wheel_geometry(state, offsets, steering, SLOPE, VEHICLE.wheel_radius)
    forward = rotation @ np.stack([np.cos(steering), np.sin(steering), np.zeros(4)])
    frames = wheel_frames(forward.T, SLOPE.normal)
    np.testing.assert_allclose(frames[:, 0], geo.heading[0], atol=1e-14)
    np.testing.assert_allclose(frames[:, 1], geo.lateral[0], atol=1e-14)
    np.testing.assert_allclose(frames[:, 2], geo.normal[0], atol=1e-14)
    v = np.random.default_rng(0).normal(size=(4, 3))
    np.testing.assert_allclose(to_world(frames, to_frame(frames, v)), v, atol=1e-14)


def test_rover_starts_where_asked_with_the_vehicles_mass(p) -> None:
    rover = _rover(p)
    body = read_body(p, rover)
    np.testing.assert_allclose(body.position, 0.0, atol=1e-12)
    np.testing.assert_allclose(body.rotation, SLOPE.initial_attitude(), atol=1e-12)
    masses = [p.getDynamicsInfo(rover.body, k, physicsClientId=rover.client)[0] for k in (-1, 0, 1, 2, 3)]
    assert sum(masses) == pytest.approx(13.4, abs=1e-12)
    wheels = read_wheels(p, rover, body.rotation, SLOPE.normal, VEHICLE.wheel_radius)
    # Wheel centres sit com_height - r below the centre of mass along the body's z axis.
    drop = -(wheels.centres @ SLOPE.normal)
    np.testing.assert_allclose(drop, VEHICLE.com_height - VEHICLE.wheel_radius, atol=1e-12)


def test_normal_force_lifts_the_rover_along_the_terrain_normal(p) -> None:
    """10 N along each wheel's z (the terrain normal) accelerates the rover at 40 N / 13.4 kg along it."""
    rover = _rover(p)
    forces = np.tile([0.0, 0.0, 10.0], (4, 1))
    body = _push(p, rover, forces, np.zeros(4))
    expected = 40.0 / rover.total_mass * STEPS * DT * SLOPE.normal
    np.testing.assert_allclose(body.velocity, expected, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(body.angular_velocity, 0.0, atol=1e-9)


def test_forward_force_drives_along_the_heading_in_the_terrain_plane(p) -> None:
    rover = _rover(p)
    heading = SLOPE.initial_attitude()[:, 0]
    body = _push(p, rover, np.tile([5.0, 0.0, 0.0], (4, 1)), np.zeros(4))
    direction = body.velocity / np.linalg.norm(body.velocity)
    np.testing.assert_allclose(direction, heading, atol=1e-6)
    assert abs(body.velocity @ SLOPE.normal) < 1e-6 * np.linalg.norm(body.velocity)
    assert np.linalg.norm(body.velocity) == pytest.approx(20.0 / rover.total_mass * STEPS * DT, rel=1e-6)


def test_steered_wheels_push_along_their_steered_heading(p) -> None:
    """With all wheels steered 30 deg left, a wheel-frame x force pushes 30 deg left of the body's x."""
    rover = _rover(p, steering=np.deg2rad([30.0] * 4))
    body = _push(p, rover, np.tile([5.0, 0.0, 0.0], (4, 1)), np.zeros(4))
    in_body = body.rotation.T @ body.velocity
    assert np.rad2deg(np.arctan2(in_body[1], in_body[0])) == pytest.approx(30.0, abs=1e-4)


def test_forces_on_the_left_wheels_turn_the_rover_right(p) -> None:
    """Forward forces on the left wheels only: moment r x F about the centre of mass, I w = M t."""
    rover = _rover(p)
    forces = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    body = _push(p, rover, forces, np.zeros(4))
    props = mass_properties(VEHICLE, 1)
    offsets_body = props.wheel_offsets[0]
    moment_body = np.cross(offsets_body, forces).sum(axis=0)  # wheel frame = body frame on the slope
    omega_body = np.linalg.solve(props.inertia[0], moment_body) * STEPS * DT
    np.testing.assert_allclose(body.rotation.T @ body.angular_velocity, omega_body, rtol=1e-3, atol=1e-5)
    assert omega_body[2] < 0.0  # yaw to the right


def test_resistive_torque_pitches_a_locked_rover_backward(p) -> None:
    """T > 0 on every locked wheel is a moment -4 T about the body's y axis (nose up)."""
    rover = _rover(p)
    body = _push(p, rover, np.zeros((4, 3)), np.full(4, 0.01))
    inertia = mass_properties(VEHICLE, 1).inertia[0]
    omega_y = -0.04 / inertia[1, 1] * STEPS * DT
    np.testing.assert_allclose(
        body.rotation.T @ body.angular_velocity, [0.0, omega_y, 0.0], rtol=1e-3, atol=1e-5
    )


def test_resistive_torque_slows_a_free_wheel(p) -> None:
    rover = _rover(p, lock_wheels=False)
    _push(p, rover, np.zeros((4, 3)), np.array([0.01, 0.0, 0.0, 0.0]))
    speeds = [s[1] for s in p.getJointStates(rover.body, [0, 1, 2, 3], physicsClientId=rover.client)]
    assert speeds[0] < 0.0  # turned backward, against forward rolling
    np.testing.assert_allclose(speeds[1:], 0.0, atol=1e-6)


def test_velocity_control_holds_the_set_speed_and_rim_speed_is_read(p) -> None:
    client = fresh_world((0.0, 0.0, 0.0), DT)
    rover = build_rover(p, client, VEHICLE, rotation=SLOPE.initial_attitude())
    set_wheel_speeds(p, rover, 0.3)
    _push(p, rover, np.zeros((4, 3)), np.full(4, 0.5))  # 0.5 N m against each motor
    body = read_body(p, rover)
    wheels = read_wheels(p, rover, body.rotation, SLOPE.normal, VEHICLE.wheel_radius)
    speeds = [s[1] for s in p.getJointStates(rover.body, [0, 1, 2, 3], physicsClientId=client)]
    np.testing.assert_allclose(speeds, 0.3, rtol=1e-6)
    # The reaction pitches the body back; the rim speed is the wheel's absolute spin about its axle.
    spin = 0.3 + wheels.axles @ body.angular_velocity
    assert np.all(spin < 0.3)
    np.testing.assert_allclose(wheels.rim_speed, VEHICLE.wheel_radius * spin, rtol=1e-6)


def test_bullet_makes_no_wheel_ground_contacts(p) -> None:
    """Even with a ground plane under it, the rover gets no contact points and falls through."""
    client = fresh_world((0.0, 0.0, -9.81), DT)
    ground = p.createMultiBody(
        0.0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client), physicsClientId=client
    )
    rover = build_rover(p, client, VEHICLE, position=(0.0, 0.0, 0.05))
    for _ in range(200):
        p.stepSimulation(physicsClientId=client)
    assert p.getContactPoints(rover.body, ground, physicsClientId=client) == ()
    # Free fall for 0.2 s, no damping: v = -g t exactly as Bullet's semi-implicit Euler gives it.
    assert read_body(p, rover).velocity[2] == pytest.approx(-9.81 * 0.2, rel=1e-9)


def test_default_damping_is_zeroed(p) -> None:
    """A spinning, drifting free rover keeps its momentum (Bullet's default damping would decay it)."""
    client = fresh_world((0.0, 0.0, 0.0), DT)
    rover = build_rover(p, client, VEHICLE)
    p.resetBaseVelocity(rover.body, [0.1, 0.0, 0.0], [0.0, 0.0, 0.5], physicsClientId=client)
    for _ in range(500):
        p.stepSimulation(physicsClientId=client)
    body = read_body(p, rover)
    assert np.linalg.norm(body.velocity) == pytest.approx(0.1, rel=1e-9)
    assert body.angular_velocity[2] == pytest.approx(0.5, rel=1e-6)
