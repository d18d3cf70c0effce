"""Slip from wheel velocities and the wheel forces the rover applies: limits, mirror symmetry, derivatives."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob_numpy_rover.slip import wheel_slip
from uqmob_numpy_rover.wheel_contact import WheelContact
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL

RIM = 0.3 * 0.055


@pytest.fixture(scope="module")
def contact() -> WheelContact:
    model = load_terrain_model("ishigami-wheel", bulldozing_ramp=np.deg2rad(1.0))
    return WheelContact(model, get_soil("lunar-simulant"), PAPER_WHEEL, damping=400.0)


def _random_velocities(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    vx = rng.uniform(-2, 2, n) * RIM
    vy = rng.uniform(-1, 1, n) * RIM
    rim = rng.choice([-1.0, 1.0], n) * rng.uniform(0.2, 1.5, n) * RIM
    return vx, vy, rim


def test_zero_speed_limits_are_finite_and_forceless() -> None:
    zero = np.zeros(3)
    slip = wheel_slip(zero, zero, zero)
    for value in vars(slip).values():
        assert np.all(np.isfinite(value))
    assert slip.scale.tolist() == [0.0, 0.0, 0.0]
    assert slip.slip_ratio.tolist() == [0.0, 0.0, 0.0] and slip.slip_angle.tolist() == [0.0, 0.0, 0.0]


def test_driving_slip_follows_eq_18_and_19() -> None:
    slip = wheel_slip(np.array([0.6 * RIM]), np.array([-0.2 * RIM]), np.array([RIM]))
    assert slip.slip_ratio[0] == pytest.approx(0.4)
    assert slip.slip_angle[0] == pytest.approx(np.arctan(-0.2 / 0.6))
    assert slip.direction[0] == 1.0 and slip.scale[0] == 1.0


def test_reversing_is_the_mirror_image() -> None:
    rng = np.random.default_rng(0)
    vx, vy, rim = _random_velocities(rng, 50)
    forward, backward = wheel_slip(vx, vy, rim), wheel_slip(-vx, vy, -rim)
    assert np.array_equal(forward.slip_ratio, backward.slip_ratio)
    assert np.array_equal(forward.slip_angle, backward.slip_angle)
    assert np.array_equal(forward.direction, -backward.direction)


@pytest.mark.parametrize("creep", [1e-3, 0.05])  # 0.05 m/s puts every test point inside the fade
def test_slip_derivatives_match_finite_differences(creep: float) -> None:
    rng = np.random.default_rng(1)
    vx, vy, rim = _random_velocities(rng, 200)
    slip = wheel_slip(vx, vy, rim, creep)
    h = 1e-9
    pairs = {
        "vx": (slip.ds_dvx, slip.dbeta_dvx, slip.dscale_dvx),
        "vy": (np.zeros_like(vx), slip.dbeta_dvy, slip.dscale_dvy),
        "rim": (slip.ds_drim, np.zeros_like(vx), slip.dscale_drim),
    }
    for name, (ds, db, dg) in pairs.items():
        args = {"vx": vx, "vy": vy, "rim": rim}
        up = wheel_slip(**{**args, name: args[name] + h}, creep_speed=creep)
        down = wheel_slip(**{**args, name: args[name] - h}, creep_speed=creep)
        smooth = (
            (up.direction == down.direction) & (np.abs(up.slip_ratio) < 1) & (np.abs(down.slip_ratio) < 1)
        )
        for analytic, a, b in (
            (ds, up.slip_ratio, down.slip_ratio),
            (db, up.slip_angle, down.slip_angle),
            (dg, up.scale, down.scale),
        ):
            numeric = (a - b) / (2 * h)
            assert np.allclose(analytic[smooth], numeric[smooth], rtol=1e-5, atol=1e-3), name
        assert smooth.sum() > 100


def test_resting_wheel_gets_only_its_normal_force(contact: WheelContact) -> None:
    zero = np.zeros((2, 4))
    result = contact.evaluate(zero, zero, zero, zero, np.full((2, 4), 8e-4), jacobian=True)
    fx, fy, fz, torque = np.moveaxis(result.forces, -1, 0)
    assert np.all(fx == 0.0) and np.all(fy == 0.0) and np.all(torque == 0.0)
    assert np.all(fz > 20.0) and np.all(np.isfinite(result.jacobian))


def test_reversing_wheel_forces_are_mirrored(contact: WheelContact) -> None:
    rng = np.random.default_rng(2)
    vx, vy, rim = _random_velocities(rng, 40)
    h, vz = np.full(40, 8e-4), rng.uniform(-1e-3, 1e-3, 40)
    forward = contact.evaluate(vx, vy, vz, rim, h, jacobian=False).forces
    backward = contact.evaluate(-vx, vy, vz, -rim, h, jacobian=False).forces
    assert np.allclose(forward * [-1, 1, 1, -1], backward, rtol=1e-12, atol=1e-12)


def test_locked_sliding_wheel_resists_the_motion(contact: WheelContact) -> None:
    """Drive off (w = 0): the horizontal force opposes the sliding velocity, any direction."""
    phi = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    vx, vy = 0.01 * np.cos(phi), 0.01 * np.sin(phi)
    f = contact.evaluate(vx, vy, np.zeros(24), np.zeros(24), np.full(24, 8e-4), jacobian=False).forces
    power = f[:, 0] * vx + f[:, 1] * vy
    assert np.all(power < 0.0)


def test_contact_jacobian_matches_finite_differences(contact: WheelContact) -> None:
    rng = np.random.default_rng(3)
    n = 60
    vx, vy, rim = _random_velocities(rng, n)
    vx = np.abs(vx) * 0.6  # forward driving states, away from the branch switches
    rim = np.abs(rim)
    vz, h = rng.uniform(-1e-3, 1e-3, n), rng.uniform(4e-4, 2e-3, n)
    q = np.stack([vx, vy, vz, rim, h])
    result = contact.evaluate(*q, jacobian=True)
    steps = np.array([1e-8, 1e-8, 1e-8, 1e-8, 1e-9])
    for j in range(5):
        dq = np.zeros((5, 1))
        dq[j] = steps[j]
        up = contact.evaluate(*(q + dq), jacobian=False).forces
        down = contact.evaluate(*(q - dq), jacobian=False).forces
        numeric = (up - down) / (2 * steps[j])
        scale = np.abs(numeric).max()
        assert np.allclose(result.jacobian[..., j], numeric, rtol=1e-3, atol=1e-4 * scale), j
