"""Reference forces of the Ishigami wheel model by adaptive quadrature (``scipy.integrate.quad``).

Slow (tens of milliseconds per wheel state) and scalar, on purpose: it integrates the definitions
in :mod:`uqmob_terramechanics.contact` to a tight tolerance on each side of ``theta_m``, without
any of the fast paths' rearrangements, so the tests and the benchmark can measure how far the
Gauss-Legendre rule is from the integral.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import quad

from uqmob_terramechanics import contact
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel, _common_shape
from uqmob_terramechanics.protocol import WheelForces, WheelState
from uqmob_terramechanics.soil import NUMERIC_FIELDS, Soil
from uqmob_terramechanics.wheel import Wheel


def quad_forces(
    state: WheelState,
    soil: Soil,
    wheel: Wheel,
    model: IshigamiWheelModel | None = None,
    epsrel: float = 1e-10,
) -> WheelForces:
    """Forces of ``model`` (default options if None) with each integral done by ``quad``.

    Examples
    --------
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> state = WheelState(0.002, 0.3, -0.1)
    >>> ref = quad_forces(state, get_soil("toyoura-sand"), PAPER_WHEEL)
    >>> fast = IshigamiWheelModel().forces(state, get_soil("toyoura-sand"), PAPER_WHEEL)
    >>> bool(abs(fast.fz - ref.fz) < 1e-3 * ref.fz)
    True
    """
    model = model if model is not None else IshigamiWheelModel()
    shape = _common_shape(state, soil)
    h, s, beta = (
        np.broadcast_to(a, shape).ravel() for a in (state.sinkage, state.slip_ratio, state.slip_angle)
    )
    fields = {
        f: np.broadcast_to(np.asarray(getattr(soil, f), dtype=np.float64), shape).ravel()
        for f in NUMERIC_FIELDS
    }
    out = np.zeros((4, h.size))
    for k in range(h.size):
        one = soil.replace(**{f: float(v[k]) for f, v in fields.items()})
        out[:, k] = _one_state(float(h[k]), float(s[k]), float(beta[k]), one, wheel, model, epsrel)
    return WheelForces(*(out[i].reshape(shape) for i in range(4)))


def _one_state(
    h: float, s: float, beta: float, soil: Soil, wheel: Wheel, model: IshigamiWheelModel, epsrel: float
) -> tuple[float, float, float, float]:
    r, b = wheel.radius, wheel.width
    if h <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    beta = float(np.clip(beta, -contact.MAX_ABS_SLIP_ANGLE, contact.MAX_ABS_SLIP_ANGLE))
    theta_f, theta_r, theta_m = (
        float(a)
        for a in contact.contact_angles(h, s, r, model.sinkage_ratio, model.theta_m_a0, model.theta_m_a1)
    )
    modulus = float(contact.pressure_modulus(soil, b, model.gravity))
    phi = np.deg2rad(float(soil.friction_angle))
    tan_phi = float(np.tan(phi))
    kx, ky = (
        float(k) for k in contact.shear_moduli(soil, beta, model.k_slip_dependent, model.k_slip_coefficients)
    )
    d1, d2 = (float(d) for d in contact.bulldozing_coefficients(phi))
    weight_density = float(soil.density) * model.gravity
    direction = float(contact.slip_direction(beta, model.bulldozing_ramp)) if model.bulldozing else 0.0

    def sigma(theta: float) -> float:
        return float(
            contact.normal_stress(theta, theta_f, theta_r, theta_m, r, modulus, float(soil.sinkage_exponent))
        )

    def tau_x(theta: float) -> float:
        j = contact.shear_displacement_x(theta, theta_f, s, r)
        return float(contact.shear_stress(j, kx, float(soil.cohesion), tan_phi, sigma(theta)))

    def tau_y(theta: float) -> float:
        j = contact.shear_displacement_y(theta, theta_f, s, beta, r)
        return float(contact.shear_stress(j, ky, float(soil.cohesion), tan_phi, sigma(theta)))

    def bulldozing(theta: float) -> float:
        depth = float(contact.rim_depth(theta, theta_f, r))
        r_b = float(contact.bulldozing_resistance(depth, float(soil.cohesion), weight_density, d1, d2))
        return r_b * (r - depth * np.cos(theta))

    def integral(f: Callable[[float], float]) -> float:
        total = 0.0
        for low, high in ((theta_r, theta_m), (theta_m, theta_f)):
            if high > low:
                total += quad(f, low, high, epsabs=0.0, epsrel=epsrel, limit=200)[0]
        return total

    fx = r * b * integral(lambda t: tau_x(t) * np.cos(t) - sigma(t) * np.sin(t))
    fz = r * b * integral(lambda t: tau_x(t) * np.sin(t) + sigma(t) * np.cos(t))
    torque = r * r * b * integral(tau_x)
    fy = r * b * integral(tau_y)
    if direction != 0.0:
        fy += direction * integral(bulldozing)
    return fx, -fy, fz, torque
