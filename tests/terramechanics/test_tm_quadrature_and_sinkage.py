"""Gauss-Legendre forces against the quad reference, the sinkage solve, Reece vs Bekker moduli."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uqmob.errors import UserInputError
from uqmob_terramechanics import contact
from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.reference import quad_forces
from uqmob_terramechanics.sinkage import sinkage_for_load
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL, Wheel

SOILS = ["lunar-simulant", "toyoura-sand"]


def accuracy_grid() -> WheelState:
    h = np.array([3e-4, 2e-3, 1.2e-2])[:, None, None]
    s = np.array([-0.5, 0.0, 0.3, 0.9, 1.0])[None, :, None]
    beta = np.deg2rad([-30.0, 0.0, 12.0])[None, None, :]
    return WheelState(h, s, beta)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("soil_name", "exponent", "options"),
    [
        *(
            (soil, None, opts)
            for soil in SOILS
            for opts in ({}, {"k_slip_dependent": True, "bulldozing_ramp": 0.3})
        ),
        # Sinkage exponents below 1: sigma ~ (theta_f - theta)^n has an unbounded slope at the
        # entry and exit angles, which plain Gauss-Legendre resolved only to 0.75 % at n = 0.3.
        ("lunar-simulant", 0.5, {}),
        ("toyoura-sand", 0.3, {}),
    ],
)
def test_gauss_legendre_matches_quad_to_a_tenth_of_a_percent(soil_name, exponent, options):
    soil, model = get_soil(soil_name), IshigamiWheelModel(**options)
    if exponent is not None:
        soil = soil.replace(sinkage_exponent=exponent)
    state = accuracy_grid()
    ref = quad_forces(state, soil, PAPER_WHEEL, model, epsrel=1e-7)
    fast = model.forces(state, soil, PAPER_WHEEL)
    total = np.sqrt(ref.fx**2 + ref.fy**2 + ref.fz**2)
    for name, floor in (("fx", total), ("fy", total), ("fz", total), ("torque", total * PAPER_WHEEL.radius)):
        exact, approx = getattr(ref, name), getattr(fast, name)
        # Relative to the component itself; components under 1% of the contact force (a drawbar
        # pull crossing zero) are held to 1e-5 of it instead.
        scale = np.maximum(np.abs(exact), 1e-2 * floor)
        assert np.all(np.abs(approx - exact) <= 1e-3 * scale), (name, np.max(np.abs(approx - exact) / scale))


@pytest.mark.parametrize("exponent", [0.3, 0.8, 1.7])
def test_graded_rule_converges_for_non_integer_exponents(exponent):
    # Plain 8-node Gauss-Legendre was 5e-4 (n = 0.3) to 3e-6 (n = 1.7) off in F_z here.
    soil = get_soil("toyoura-sand").replace(sinkage_exponent=exponent)
    state = WheelState(5e-3, 0.4, -0.2)
    ref = float(quad_forces(state, soil, PAPER_WHEEL, epsrel=1e-12).fz)
    errors = [
        abs(float(IshigamiWheelModel(nodes=n).forces(state, soil, PAPER_WHEEL).fz) - ref) / ref
        for n in (4, 8, 16)
    ]
    assert errors[1] < 1e-5 and errors[2] < errors[1] < errors[0]


def test_gauss_legendre_converges_toward_quad():
    soil, state = get_soil("toyoura-sand"), WheelState(5e-3, 0.4, -0.2)
    ref = quad_forces(state, soil, PAPER_WHEEL, epsrel=1e-11).fz
    errors = [
        abs(float(IshigamiWheelModel(nodes=n).forces(state, soil, PAPER_WHEEL).fz - ref))
        for n in (2, 4, 8, 16)
    ]
    assert all(later < earlier for earlier, later in itertools.pairwise(errors))
    assert errors[-1] < 1e-5 * abs(float(ref))


@pytest.mark.parametrize("soil_name", SOILS)
def test_reece_and_bekker_forms_give_the_same_stresses_for_equivalent_moduli(soil_name):
    reece = get_soil(soil_name)
    b, n, g = PAPER_WHEEL.width, reece.sinkage_exponent, 9.81
    # (c k_c' + rho g b k_phi')(z/b)^n == (k_c/b + k_phi) z^n with these Bekker moduli:
    bekker = reece.replace(
        pressure_sinkage="bekker",
        k_c=reece.cohesion * reece.k_c * b ** (1.0 - n),
        k_phi=reece.density * g * reece.k_phi * b ** (1.0 - n),
    )
    np.testing.assert_allclose(
        contact.pressure_modulus(bekker, b, g), contact.pressure_modulus(reece, b, g), rtol=1e-13
    )
    theta = np.linspace(-0.2, 0.3, 11)
    args = (0.3, -0.2, 0.12, PAPER_WHEEL.radius)
    sigma_r = contact.normal_stress(theta, *args, contact.pressure_modulus(reece, b, g), n)
    sigma_b = contact.normal_stress(theta, *args, contact.pressure_modulus(bekker, b, g), n)
    np.testing.assert_allclose(sigma_b, sigma_r, rtol=1e-13)
    state = WheelState(np.array([1e-3, 8e-3]), 0.4, -0.1)
    for engine in ("numba", "numpy"):
        fr = IshigamiWheelModel(engine=engine).forces(state, reece, PAPER_WHEEL)
        fb = IshigamiWheelModel(engine=engine).forces(state, bekker, PAPER_WHEEL)
        np.testing.assert_allclose(fb.as_array(), fr.as_array(), rtol=1e-12)


def test_reece_modulus_scales_with_width_as_the_paper_writes():
    soil = get_soil("toyoura-sand")
    z, r = 4e-3, PAPER_WHEEL.radius
    for b in (0.04, 0.06, 0.1):
        expected = (soil.cohesion * soil.k_c + soil.density * 9.81 * b * soil.k_phi) * (
            z / b
        ) ** soil.sinkage_exponent
        theta_f = float(contact.contact_angles(z, 0.0, r)[0])
        sigma = contact.normal_stress(0.0, theta_f, -theta_f, 0.0, r, contact.pressure_modulus(soil, b), 1.7)
        np.testing.assert_allclose(sigma, expected, rtol=1e-12)


@pytest.mark.parametrize("soil_name", SOILS)
@pytest.mark.parametrize(
    "model", [IshigamiWheelModel(), BekkerWongWheelModel()], ids=["ishigami", "bekker-wong"]
)
def test_sinkage_solve_carries_the_load(soil_name, model):
    load = np.array([0.0, 1e-9, 0.5, 10.0, 33.0, 120.0, 1e7])
    slip = np.array([0.0, 0.4, 0.9])[:, None]
    sol = sinkage_for_load(
        load, get_soil(soil_name), PAPER_WHEEL, slip_ratio=slip, slip_angle=-0.2, model=model
    )
    assert sol.sinkage.shape == (3, 7) and np.all(np.isfinite(sol.sinkage))
    solved = sol.converged & (load > 0)
    assert solved[:, 1:6].all()
    np.testing.assert_allclose(sol.forces.fz[solved], np.broadcast_to(load, (3, 7))[solved], rtol=1e-6)
    np.testing.assert_array_equal(sol.sinkage[:, 0], 0.0)
    assert sol.buried[:, 6].all() and not sol.converged[:, 6].any() and not sol.buried[:, :6].any()
    np.testing.assert_array_equal(sol.sinkage[:, 6], PAPER_WHEEL.radius)
    assert np.all(np.diff(sol.sinkage, axis=1) > 0.0)  # heavier sinks deeper
    assert np.all(sol.iterations <= 100)


#: docs/terramechanics.md, "Plausibility, paper rover": static sinkage [mm] (ishigami-wheel,
#: bekker-wong), normal stiffness [kN/m] and natural frequency [rad/s] on a quarter of 13.4 kg,
#: to the digits printed there.
DOCUMENTED = {
    "lunar-simulant": {"sinkage_mm": (0.79, 0.99), "stiffness_kn_m": 62.0, "frequency_rad_s": 136.0},
    "toyoura-sand": {"sinkage_mm": (7.4, 7.8), "stiffness_kn_m": 9.6, "frequency_rad_s": 54.0},
}


@pytest.mark.parametrize("soil_name", sorted(DOCUMENTED))
def test_paper_rover_static_sinkage_and_stiffness_are_the_documented_values(soil_name):
    weight = 13.4 * 9.81 / 4
    soil = get_soil(soil_name)
    documented = DOCUMENTED[soil_name]
    ishigami = float(sinkage_for_load(weight, soil, PAPER_WHEEL).sinkage)
    bekker = float(sinkage_for_load(weight, soil, PAPER_WHEEL, model=BekkerWongWheelModel()).sinkage)
    digits = 2 if soil_name == "lunar-simulant" else 1  # as printed: 0.79 mm, 7.4 mm
    assert (round(1e3 * ishigami, digits), round(1e3 * bekker, digits)) == documented["sinkage_mm"]
    # Normal stiffness dF_z/dh at the static point, by central differences.
    dh = 1e-7
    fz = (
        IshigamiWheelModel()
        .forces(WheelState(np.array([ishigami - dh, ishigami + dh]), 0.0, 0.0), soil, PAPER_WHEEL)
        .fz
    )
    stiffness = (fz[1] - fz[0]) / (2 * dh)
    printed = documented["stiffness_kn_m"]
    assert stiffness / 1e3 == pytest.approx(printed, abs=0.5 if printed > 10 else 0.05)
    assert np.sqrt(stiffness / (13.4 / 4)) == pytest.approx(documented["frequency_rad_s"], abs=0.5)


def test_sinkage_solve_rejects_bad_loads_and_handles_array_soils():
    soil = get_soil("lunar-simulant")
    for bad in (-1.0, np.nan, [1.0, np.inf]):
        with pytest.raises(UserInputError, match="load"):
            sinkage_for_load(bad, soil, PAPER_WHEEL)
    with pytest.raises(UserInputError, match="max_sinkage"):
        sinkage_for_load(1.0, soil, PAPER_WHEEL, max_sinkage=0.0)
    soils = soil.replace(cohesion=np.array([[4000.0], [8000.0], [12000.0]]))
    sol = sinkage_for_load(np.array([20.0, 40.0]), soils, Wheel(0.1, 0.1))
    assert sol.sinkage.shape == (3, 2) and sol.converged.all()
    assert np.all(np.diff(sol.sinkage, axis=0) < 0.0)  # more cohesion, less sinkage
