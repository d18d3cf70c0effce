"""Properties over random inputs, the analytic no-shear limit, and the kinematics-to-forces chain."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel, mean_shear_mobilisation
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.kinematics import slip_angle, slip_ratio
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL, Wheel

FAST, SLOW = IshigamiWheelModel(), IshigamiWheelModel(engine="numpy")

soils = st.builds(
    lambda base, c, phi, n, kx, bekker: get_soil(base).replace(
        cohesion=c,
        friction_angle=phi,
        sinkage_exponent=n,
        shear_modulus_x=kx,
        **({"pressure_sinkage": "bekker", "k_c": 2e4, "k_phi": 8e5} if bekker else {}),
    ),
    st.sampled_from(["lunar-simulant", "toyoura-sand"]),
    st.floats(0.0, 2e4),
    st.floats(0.0, 60.0),
    st.floats(0.3, 2.5),
    st.floats(1e-3, 0.2),
    st.booleans(),
)
states = st.tuples(st.floats(-1e-3, 0.05), st.floats(-1.0, 1.0), st.floats(-1.5, 1.5))


@settings(max_examples=60, deadline=None)
@given(soil=soils, state=states)
def test_engines_agree_and_side_force_is_odd_for_any_soil(soil, state):
    h, s, beta = state
    both = WheelState(h, s, np.array([beta, -beta]))
    fast, slow = FAST.forces(both, soil, PAPER_WHEEL), SLOW.forces(both, soil, PAPER_WHEEL)
    scale = np.abs(slow.as_array()).max() + 1e-300
    assert np.all(np.abs(fast.as_array() - slow.as_array()) <= 1e-12 * scale)
    assert np.all(np.isfinite(fast.as_array()))
    assert fast.fy[0] == pytest.approx(-fast.fy[1], rel=1e-12, abs=1e-12 * scale)
    assert fast.fx[0] == pytest.approx(fast.fx[1], rel=1e-12, abs=1e-12 * scale)
    if h > 1e-9 and beta != 0.0 and (soil.cohesion > 0 or soil.friction_angle > 0):
        assert np.sign(fast.fy[0]) == -np.sign(beta)  # resists the lateral slip


@pytest.mark.parametrize("soil_name", ["lunar-simulant", "toyoura-sand"])
def test_no_shear_limit_is_bekkers_rigid_wheel(soil_name):
    # No shear, no rear region: eq. (20) is then exactly Bekker's compaction resistance, since
    # r sin(theta) d(theta) = dz, and eq. (22) tends to the closed-form load as z/r -> 0.
    soil = get_soil(soil_name).replace(cohesion=0.0, friction_angle=0.0)
    model = IshigamiWheelModel(nodes=24, sinkage_ratio=0.0, theta_m_a0=0.0, theta_m_a1=0.0, bulldozing=False)
    z = np.array([1e-4, 1e-3, 5e-3])
    ours = model.forces(WheelState(z, 0.0, 0.0), soil, PAPER_WHEEL)
    bekker = BekkerWongWheelModel().forces(WheelState(z, 0.0, 0.0), soil, PAPER_WHEEL)
    # s = 0: F_x = -R_c in both (to the rule's accuracy on the z^n endpoint behaviour for n = 1.7).
    np.testing.assert_allclose(ours.fx, bekker.fx, rtol=1e-6)
    rel = np.abs(ours.fz / bekker.fz - 1.0)
    assert np.all(rel < 3.0 * z / PAPER_WHEEL.radius) and rel[0] < rel[-1]


def test_bekker_wong_closed_form_properties():
    soil, wheel = get_soil("toyoura-sand"), Wheel(0.1, 0.1)
    model = BekkerWongWheelModel()
    f = model.forces(WheelState(4e-3, np.linspace(0.0, 1.0, 11), 0.0), soil, wheel)
    assert f.fx[0] < 0.0 and np.all(np.diff(f.fx) > 0.0) and np.all(f.fy == 0.0)
    np.testing.assert_allclose(f.torque, wheel.radius * (f.fx - f.fx[0]), rtol=1e-12)
    mirrored = model.forces(WheelState(4e-3, 0.3, np.array([-0.4, 0.4])), soil, wheel)
    assert mirrored.fy[0] == -mirrored.fy[1] > 0.0
    x = np.array([1e-7, 1e-3, 1.0, 50.0])
    series = x / 2 - x**2 / 6 + x**3 / 24  # the direct formula cancels for small x
    exact = np.where(x < 1e-3, series, 1.0 - (1.0 - np.exp(-x)) / x)
    np.testing.assert_allclose(mean_shear_mobilisation(x), exact, rtol=1e-6)
    assert np.all(model.forces(WheelState(0.0, 0.5, 0.5), soil, wheel).as_array() == 0.0)


def test_start_and_stall_states_from_kinematics_give_finite_forces():
    # w = 0 at start (locked wheel sliding), v_x = 0 when stuck, both velocities zero at rest.
    w = np.array([0.0, 0.3, 0.0, 0.3])
    vx = np.array([0.01, 0.0, 0.0, 0.0165])
    vy = np.array([-0.003, -0.004, 0.0, 0.0])
    state = WheelState(2e-3, slip_ratio(w, PAPER_WHEEL.radius, vx), slip_angle(vx, vy))
    np.testing.assert_array_equal(state.slip_ratio, [-1.0, 1.0, 0.0, 0.0])
    for soil_name in ("lunar-simulant", "toyoura-sand"):
        f = FAST.forces(state, get_soil(soil_name), PAPER_WHEEL)
        assert np.all(np.isfinite(f.as_array()))
        assert f.fx[0] < 0.0 < f.fx[1]  # a locked wheel is braked, a spinning one pulls
        assert f.fy[0] > 0.0 and f.fy[1] > 0.0  # both slide toward -y
