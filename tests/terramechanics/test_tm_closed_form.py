"""Hand and closed-form values for the pieces the quad reference shares with the engines.

``reference.quad_forces`` integrates the functions of ``contact.py``, so an error in the lateral
shear, the bulldozing resistance or its lever arm would be in both. These checks are written
from the equations alone (angles, D1, the integrals), not from ``contact.py``.
"""

from __future__ import annotations

import math

import pytest

from uqmob_terramechanics import contact
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.reference import quad_forces
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import Wheel

WHEEL = Wheel(0.05, 0.04)
LAM = 0.9


def angles(h: float) -> tuple[float, float]:
    r = WHEEL.radius
    return math.acos(1.0 - h / r), -math.acos(1.0 - LAM * h / r)


def test_lateral_shear_stress_at_a_hand_computed_angle():
    # r = 0.05, theta_f = 0.3, theta = 0.1, s = 0.5, tan(beta) = 0.2:
    # j_y = 0.05 * 0.5 * 0.2 * 0.2 = 1 mm; k_y = 1 mm; c + sigma tan(45 deg) = 1000 + 2000.
    j = contact.shear_displacement_y(0.1, 0.3, 0.5, math.atan(0.2), 0.05)
    assert float(j) == pytest.approx(1e-3, rel=1e-14)
    tau = contact.shear_stress(j, 1e-3, 1000.0, math.tan(math.radians(45.0)), 2000.0)
    assert float(tau) == pytest.approx(3000.0 * (1.0 - math.exp(-1.0)), rel=1e-14)  # 1896.36 Pa
    assert float(contact.shear_stress(-j, 1e-3, 1000.0, 1.0, 2000.0)) == pytest.approx(-float(tau))


@pytest.mark.parametrize("engine", ["numba", "numpy", "quad"])
@pytest.mark.parametrize(("h", "s", "beta_deg"), [(2e-3, 0.3, -10.0), (8e-3, 0.7, 25.0), (5e-4, -0.4, -3.0)])
def test_side_force_of_a_cohesion_only_soil_in_closed_form(engine, h, s, beta_deg):
    # No normal stress (k_c = k_phi = 0) and no weight (gravity = 0): the lateral stress is the
    # cohesion c (1 - exp(-|j_y|/k_y)) sign(j_y) with j_y = A (theta_f - theta), A = r (1 - s) tan(beta),
    # and the side wall resists with D1 c h(theta) over the lever arm r - h(theta) cos(theta).
    c, k_y, phi = 500.0, 0.02, math.radians(30.0)
    soil = get_soil("lunar-simulant").replace(
        cohesion=c, k_c=0.0, k_phi=0.0, friction_angle=30.0, shear_modulus_y=k_y
    )
    r, b = WHEEL.radius, WHEEL.width
    beta = math.radians(beta_deg)
    theta_f, theta_r = angles(h)
    length = theta_f - theta_r

    # int c (1 - exp(-A (theta_f - theta) / k)) dtheta over [theta_r, theta_f], times sign(A).
    a = abs(r * (1.0 - s) * math.tan(beta))
    shear = math.copysign(c * (length - k_y / a * (1.0 - math.exp(-a * length / k_y))), beta)

    # D1 at phi = 30 deg: X_c = 30 deg, cot 30 + tan 60 = 2 sqrt 3. With C = cos(theta_f):
    # int h (r - h cos) = r^2 [sin - C t] - r^2 [sin - sin^3/3 - 2C (t/2 + sin(2t)/4) + C^2 sin].
    d1 = 2.0 * math.sqrt(3.0)
    cf = math.cos(theta_f)

    def antiderivative(t: float) -> float:
        lever = math.sin(t) - cf * t
        squared = math.sin(t) - math.sin(t) ** 3 / 3.0 - 2.0 * cf * (t / 2.0 + math.sin(2.0 * t) / 4.0)
        return r * r * lever - r * r * (squared + cf * cf * math.sin(t))

    bulldozing = d1 * c * (antiderivative(theta_f) - antiderivative(theta_r))
    expected_fy = -(r * b * shear + math.copysign(bulldozing, beta))
    assert abs(d1 - float(contact.bulldozing_coefficients(phi)[0])) < 1e-12

    state = WheelState(h, s, beta)
    on, off = IshigamiWheelModel(gravity=0.0), IshigamiWheelModel(gravity=0.0, bulldozing=False)
    if engine == "quad":
        f_on, f_off = quad_forces(state, soil, WHEEL, on), quad_forces(state, soil, WHEEL, off)
    else:
        f_on = IshigamiWheelModel(gravity=0.0, engine=engine).forces(state, soil, WHEEL)
        f_off = IshigamiWheelModel(gravity=0.0, bulldozing=False, engine=engine).forces(state, soil, WHEEL)
    assert float(f_off.fy) == pytest.approx(-r * b * shear, rel=1e-9)
    assert float(f_on.fy) == pytest.approx(expected_fy, rel=1e-9)
    assert float(f_on.fy - f_off.fy) == pytest.approx(-math.copysign(bulldozing, beta), rel=1e-9)


@pytest.mark.parametrize("engine", ["numba", "numpy"])
def test_weight_term_of_bulldozing_against_an_independent_integral(engine):
    # Frictionless, weightful soil wall: R_b = D1 (c h + D2 rho g h^2 / 2) with phi = 0 -> D1 = 2, D2 = 1.
    from scipy.integrate import quad

    rho, g, c = 1500.0, 9.81, 300.0
    soil = get_soil("toyoura-sand").replace(cohesion=c, friction_angle=0.0, density=rho)
    h, beta = 6e-3, math.radians(-12.0)
    theta_f, theta_r = angles(h)
    r = WHEEL.radius

    def integrand(t: float) -> float:
        depth = r * (math.cos(t) - math.cos(theta_f))
        return 2.0 * (c * depth + rho * g * depth**2 / 2.0) * (r - depth * math.cos(t))

    expected = quad(integrand, theta_r, theta_f, epsabs=0.0, epsrel=1e-13)[0]
    state = WheelState(h, 0.4, beta)
    # 24 nodes per side: the quadrature error (1e-10 with the default 8) is out of the way.
    on = IshigamiWheelModel(nodes=24, engine=engine).forces(state, soil, WHEEL)
    off = IshigamiWheelModel(nodes=24, engine=engine, bulldozing=False).forces(state, soil, WHEEL)
    assert float(on.fy - off.fy) == pytest.approx(expected, rel=1e-12)  # beta < 0: pushes to +y
