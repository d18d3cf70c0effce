"""The compiled per-step kernels equal the readable definitions they stand in for, at round-off."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uqmob_bullet_rover._compiled import body_state, wheel_kinematics, world_loads
from uqmob_bullet_rover.client import import_pybullet
from uqmob_bullet_rover.frames import to_frame, wheel_frames
from uqmob_bullet_rover.multibody import steered_axles
from uqmob_numpy_rover.frames import Slope
from uqmob_numpy_rover.kernels import contact_forces, contact_inputs
from uqmob_numpy_rover.wheel_contact import WheelContact
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import Wheel

RNG = np.random.default_rng(7)
RADIUS = 0.055


def test_body_state_rotation_is_bullets() -> None:
    p = import_pybullet()
    for quat in Rotation.random(10, random_state=3).as_quat():
        rotation, _, _ = body_state(np.zeros(3), quat, np.zeros(3), np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(
            rotation, np.reshape(p.getMatrixFromQuaternion(quat.tolist()), (3, 3)), atol=1e-12
        )


def test_body_state_moves_the_reference_point_rigidly() -> None:
    quat = Rotation.random(random_state=4).as_quat()
    offset, omega = np.array([0.0, 0.0, 0.01]), np.array([0.3, -0.2, 0.5])
    rotation, position, velocity = body_state(np.ones(3), quat, np.zeros(3), omega, offset)
    np.testing.assert_allclose(position, 1.0 - rotation @ offset, atol=1e-15)
    np.testing.assert_allclose(velocity, -np.cross(omega, rotation @ offset), atol=1e-15)


def test_wheel_kinematics_matches_the_numpy_definitions() -> None:
    rotation = Rotation.from_euler("zyx", [15.0, 4.0, -9.0], degrees=True).as_matrix()
    axles_body = steered_axles(np.deg2rad([12.0, 12.0, 0.0, -3.0]))
    normal = Slope(20.0, 35.0).normal
    centres, velocities, spins = (RNG.normal(size=(4, 3)) * 0.1 for _ in range(3))
    frames, axles, local, rim, sinkage = wheel_kinematics(
        rotation, centres, velocities, spins, axles_body, normal, RADIUS
    )
    world_axles = axles_body @ rotation.T
    reference = wheel_frames(np.cross(world_axles, rotation[:, 2]), normal)
    np.testing.assert_allclose(frames, reference, atol=1e-14)
    np.testing.assert_allclose(axles, world_axles, atol=1e-15)
    np.testing.assert_allclose(local, to_frame(reference, velocities), atol=1e-15)
    np.testing.assert_allclose(rim, RADIUS * np.sum(spins * world_axles, axis=1), atol=1e-15)
    np.testing.assert_allclose(sinkage, RADIUS - centres @ normal, atol=1e-15)


@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_world_loads_of_numpy_rovers_wheel_contact(soil: str) -> None:
    """The traverse's per-step chain (numpy-rover's compiled contact, then world_loads) equals
    ``WheelContact.evaluate`` followed by the readable frame change, for forward, reversing, braking,
    creeping and airborne wheels with the damper."""
    contact = WheelContact(load_terrain_model("ishigami-wheel"), get_soil(soil), Wheel(RADIUS, 0.06), 250.0)
    n = 64
    local = np.column_stack([RNG.normal(0.0, 0.01, n), RNG.normal(0.0, 0.005, n), RNG.normal(0.0, 0.01, n)])
    local[:8] *= 0.02  # below the creep speed
    rim = RNG.normal(0.0, 0.0165, n)
    rim[8:12] = 0.0  # locked wheels
    sinkage = RNG.uniform(-0.002, 0.01, n)
    reference = contact.evaluate(local[:, 0], local[:, 1], local[:, 2], rim, sinkage, jacobian=False)
    slip_ratio, slip_angle, direction, scale, scale_long = contact_inputs(local, rim, contact.creep_speed)
    raw = contact.soil_forces(sinkage, slip_ratio, slip_angle)
    forces = contact_forces(raw, direction, scale, scale_long, sinkage, local[:, 2], float(contact.damping))
    np.testing.assert_allclose(forces, reference.forces, rtol=1e-13, atol=1e-12)
    frames = wheel_frames(RNG.normal(size=(n, 3)), Slope(10.0).normal)
    axles = RNG.normal(size=(n, 3))
    world, moments = world_loads(forces, frames, axles)
    np.testing.assert_allclose(world, np.einsum("kij,ki->kj", frames, reference.forces[:, :3]), atol=1e-12)
    np.testing.assert_allclose(moments, -reference.forces[:, 3:] * axles, atol=1e-15)
