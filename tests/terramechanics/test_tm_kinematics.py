"""Slip ratio and slip angle (eqs. 18-19) with their guarded limits."""

from __future__ import annotations

import numpy as np

from uqmob_terramechanics.kinematics import slip_angle, slip_ratio


def test_driving_and_braking_branches_match_eq_18():
    r = 0.05
    w = np.array([2.0, 2.0, 1.0, -2.0])
    vx = np.array([0.06, 0.1, 0.1, -0.06])
    expected = np.array([(0.1 - 0.06) / 0.1, 0.0, (0.05 - 0.1) / 0.1, (-0.1 + 0.06) / -0.1])
    np.testing.assert_allclose(slip_ratio(w, r, vx), expected, rtol=1e-14)


def test_limits_are_finite_and_bounded():
    w = np.array([0.0, 0.0, 3.0, 0.0, 1e-300])
    vx = np.array([0.0, 0.2, 0.0, -0.2, 0.0])
    s = slip_ratio(w, 0.055, vx)
    np.testing.assert_array_equal(s, [0.0, -1.0, 1.0, -1.0, 1.0])
    grid_w, grid_v = np.meshgrid(np.linspace(-5, 5, 41), np.linspace(-0.3, 0.3, 41))
    s = slip_ratio(grid_w, 0.055, grid_v)
    assert np.all(np.isfinite(s)) and np.all(np.abs(s) <= 1.0)


def test_slip_angle_is_eq_19_forward_and_keeps_the_lateral_sign():
    vx = np.array([0.1, 0.1, -0.1, 0.0, 0.0])
    vy = np.array([0.05, -0.05, -0.05, 0.02, 0.0])
    beta = slip_angle(vx, vy)
    np.testing.assert_allclose(beta[:2], np.arctan(vy[:2] / vx[:2]), rtol=1e-15)
    assert np.all(np.sign(beta) == np.sign(vy))
    assert beta[3] == np.pi / 2 and beta[4] == 0.0
