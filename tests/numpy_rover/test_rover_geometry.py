"""Vehicle definition and frames: masses, inertias, rotations and the slope's geometry."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from uqmob.errors import UserInputError
from uqmob_numpy_rover.frames import Slope, cross, roll_pitch_yaw, rotation_from_vector
from uqmob_numpy_rover.vehicle import (
    WHEEL_NAMES,
    Vehicle,
    box_inertia,
    get_vehicle,
    mass_properties,
    vehicle_parameters,
)

angles = st.floats(-3.0, 3.0)


def test_paper_rover_mass_and_wheels() -> None:
    rover = Vehicle()
    assert rover.total_mass == pytest.approx(13.4, abs=1e-12)
    assert 2 * rover.wheel_radius == pytest.approx(0.11) and rover.wheel_width == pytest.approx(0.06)
    mp = mass_properties(rover, 1)
    # The wheels fit the paper's 0.44 m x 0.30 m envelope.
    extent = np.abs(mp.wheel_offsets[0]).max(axis=0)
    assert extent[0] + rover.wheel_radius == pytest.approx(0.22)
    assert extent[1] + rover.wheel_width / 2 == pytest.approx(0.15)
    assert list(WHEEL_NAMES) == ["front_left", "front_right", "rear_left", "rear_right"]


def test_wheel_centres_sit_a_wheel_radius_above_the_contact_plane() -> None:
    rover = Vehicle(com_height=0.12)
    mp = mass_properties(rover, 1)
    assert np.allclose(mp.wheel_offsets[0, :, 2], rover.wheel_radius - 0.12)


def test_inertia_matches_parts_about_common_centre() -> None:
    """Composite inertia equals the sum of body and wheels moved to the centre of mass, computed apart."""
    rover = Vehicle()
    mp = mass_properties(rover, 1)
    r, b, m_w, m_b = rover.wheel_radius, rover.wheel_width, rover.wheel_mass, rover.body_mass
    wheels = mp.wheel_offsets[0]
    body_z = -m_w * wheels[:, 2].sum() / m_b  # the centre of mass is the origin
    assert m_b * body_z + m_w * wheels[:, 2].sum() == pytest.approx(0.0, abs=1e-15)
    expected = np.diag(box_inertia(m_b, 0.44, 0.30, 0.30))
    expected += m_b * np.diag([body_z**2, body_z**2, 0.0])
    cylinder = np.diag([m_w * (3 * r**2 + b**2) / 12, m_w * r**2 / 2, m_w * (3 * r**2 + b**2) / 12])
    for d in wheels:
        expected += cylinder + m_w * (d @ d * np.eye(3) - np.outer(d, d))
    assert np.allclose(mp.inertia[0], expected, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(mp.inertia[0]) > 0)


def test_per_sample_vehicle_fields_broadcast() -> None:
    mp = mass_properties(Vehicle(body_mass=np.array([10.0, 12.0]), wheelbase=np.array([0.3, 0.4])), 2)
    assert mp.mass.tolist() == pytest.approx([11.2, 13.2])
    assert mp.wheel_offsets[:, 0, 0].tolist() == pytest.approx([0.15, 0.2])


def test_vehicle_table_errors_name_key_and_value() -> None:
    with pytest.raises(UserInputError, match="did you mean 'wheelbase'"):
        get_vehicle({"wheel_base": 0.3})
    with pytest.raises(UserInputError, match=r"vehicle body_mass = -1.0: must be a positive finite number"):
        get_vehicle({"body_mass": -1.0})
    assert "wheel_radius" not in vehicle_parameters()  # one wheel size per batch: not uncertain


@settings(max_examples=40, deadline=None)
@given(st.tuples(angles, angles, angles))
def test_rodrigues_matches_scipy(v: tuple[float, float, float]) -> None:
    rotvec = np.array(v)
    ours = rotation_from_vector(rotvec)
    assert np.allclose(ours, Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-13)
    assert np.allclose(ours @ ours.T, np.eye(3), atol=1e-13)


def test_rodrigues_small_angle_series_is_continuous() -> None:
    for eps in (1e-9, 1e-7, 1e-5):
        v = np.array([eps, -2 * eps, 0.5 * eps])
        assert np.allclose(rotation_from_vector(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-1.5, 1.5), st.floats(-3.0, 3.0))
def test_roll_pitch_yaw_inverts_zyx_euler(roll: float, pitch: float, yaw: float) -> None:
    matrix = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    assert np.allclose(roll_pitch_yaw(matrix), [roll, pitch, yaw], atol=1e-9)


def test_cross_matches_numpy() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(5, 4, 3)), rng.normal(size=(5, 4, 3))
    assert np.allclose(cross(a, b), np.cross(a, b), rtol=0, atol=1e-15)


@pytest.mark.parametrize("heading", [0.0, 30.0, 90.0, -45.0])
def test_slope_plane_rises_uphill_at_its_angle(heading: float) -> None:
    slope = Slope(10.0, heading)
    n = slope.normal
    assert np.linalg.norm(n) == pytest.approx(1.0)
    # A point on the surface 1 m uphill (horizontally) is tan(10 deg) higher.
    on_surface = slope.uphill + np.array([0.0, 0.0, np.tan(np.deg2rad(10.0))])
    assert slope.height_above(on_surface) == pytest.approx(0.0, abs=1e-15)
    along_contour = np.cross([0.0, 0.0, 1.0], slope.uphill)
    assert slope.height_above(along_contour) == pytest.approx(0.0, abs=1e-15)
    attitude = slope.initial_attitude()
    assert np.allclose(attitude @ attitude.T, np.eye(3), atol=1e-15)
    assert np.allclose(attitude[:, 2], n) and attitude[1, 0] == pytest.approx(0.0, abs=1e-15)


def test_side_slope_attitude_is_a_roll_by_the_slope_angle() -> None:
    rpy = np.rad2deg(roll_pitch_yaw(Slope(10.0, 0.0).initial_attitude()))
    assert rpy == pytest.approx([10.0, 0.0, 0.0], abs=1e-12)
    rpy_up = np.rad2deg(roll_pitch_yaw(Slope(10.0, 90.0).initial_attitude()))
    assert rpy_up == pytest.approx([0.0, -10.0, 0.0], abs=1e-12)  # nose up the slope
