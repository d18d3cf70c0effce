"""The pieces of the Ishigami wheel model, eqs. (20)-(24), as plain vectorised numpy functions.

These are the readable definitions. The Gauss-Legendre path of
:class:`~uqmob_terramechanics.ishigami_model.IshigamiWheelModel` evaluates them at quadrature
nodes, the :mod:`~uqmob_terramechanics.reference` path integrates them with ``scipy.integrate.quad``,
and the compiled kernel in :mod:`~uqmob_terramechanics._kernel` is tested against them.

Angles are measured from the downward vertical through the axle, positive toward the front:
the contact patch runs from the exit angle ``theta_r <= 0`` to the entry angle ``theta_f >= 0``.
All functions broadcast their arguments.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from uqmob_terramechanics.soil import Soil, check_pressure_sinkage

Array = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike

#: |slip angle| is capped just below 90 deg so that tan(beta) stays finite (pure lateral sliding).
MAX_ABS_SLIP_ANGLE = 0.5 * np.pi - 1e-6


def contact_angles(
    sinkage: ArrayLike,
    slip_ratio: ArrayLike,
    radius: float,
    sinkage_ratio: float = 0.9,
    theta_m_a0: float = 0.4,
    theta_m_a1: float = 0.15,
) -> tuple[Array, Array, Array]:
    """Entry, exit and maximum-stress angles [rad] of the contact patch.

    ``theta_f = arccos(1 - h/r)``, ``theta_r = -arccos(1 - lam*h/r)``,
    ``theta_m = (a0 + a1*s)*theta_f`` kept inside ``[theta_r, theta_f]``. Negative sinkage is no
    contact (all three zero); sinkage beyond the wheel diameter is capped there.

    Examples
    --------
    >>> tf, tr, tm = contact_angles(0.055, 0.0, 0.055, sinkage_ratio=0.0)
    >>> round(float(tf), 6), float(tr), round(float(tm / tf), 6)
    (1.570796, -0.0, 0.4)
    """
    h = np.clip(np.asarray(sinkage, dtype=np.float64), 0.0, 2.0 * radius)
    # arccos(1 - x) = 2 arcsin(sqrt(x/2)), without the cancellation in 1 - x at micrometre sinkage.
    theta_f = 2.0 * np.arcsin(np.sqrt(0.5 * h / radius))
    theta_r = -2.0 * np.arcsin(np.sqrt(np.minimum(0.5 * sinkage_ratio * h / radius, 1.0)))
    theta_m = np.clip((theta_m_a0 + theta_m_a1 * np.asarray(slip_ratio)) * theta_f, theta_r, theta_f)
    return theta_f, theta_r, theta_m


def pressure_modulus(soil: Soil, width: float, gravity: float = 9.81) -> Array:
    """The modulus K [Pa/m^n] of the pressure-sinkage law ``p = K z^n`` at depth z.

    Reece form (dimensionless moduli, the paper's eq. 23): ``K = (c k_c + rho g b k_phi) / b^n``,
    so that ``K z^n = (c k_c + rho g b k_phi)(z/b)^n``. Bekker form: ``K = k_c/b + k_phi``.

    Examples
    --------
    >>> from uqmob_terramechanics.soil import get_soil
    >>> round(float(pressure_modulus(get_soil("lunar-simulant"), 0.06)) / 1e6, 2)
    79.52
    """
    check_pressure_sinkage(soil.pressure_sinkage)
    n = np.asarray(soil.sinkage_exponent, dtype=np.float64)
    if soil.pressure_sinkage == "bekker":
        return np.asarray(soil.k_c / width + soil.k_phi, dtype=np.float64)
    weight_density = np.asarray(soil.density, dtype=np.float64) * gravity
    return np.asarray((soil.cohesion * soil.k_c + weight_density * width * soil.k_phi) / width**n)


def equivalent_stress_angle(
    theta: ArrayLike, theta_f: ArrayLike, theta_r: ArrayLike, theta_m: ArrayLike
) -> Array:
    """The angle at which eq. (23) evaluates the front-region law.

    In front of ``theta_m`` this is ``theta`` itself; behind it the rear region is mapped linearly
    onto the front one, ``theta_f - (theta - theta_r)(theta_f - theta_m)/(theta_m - theta_r)``,
    so the stress rises from zero at ``theta_r`` to its peak at ``theta_m``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    theta_f, theta_r, theta_m = (np.asarray(a, dtype=np.float64) for a in (theta_f, theta_r, theta_m))
    rear_span = theta_m - theta_r
    safe_span = np.where(rear_span > 0.0, rear_span, 1.0)
    mapped = theta_f - (theta - theta_r) * (theta_f - theta_m) / safe_span
    return np.where(theta >= theta_m, theta, mapped)


def normal_stress(
    theta: ArrayLike,
    theta_f: ArrayLike,
    theta_r: ArrayLike,
    theta_m: ArrayLike,
    radius: float,
    modulus: ArrayLike,
    exponent: ArrayLike,
) -> Array:
    """Normal stress sigma(theta) [Pa] of eq. (23): ``K (r (cos theta_eq - cos theta_f))^n``.

    Examples
    --------
    >>> s = normal_stress([0.0, 0.1, 0.2], 0.2, -0.1, 0.1, 0.05, 1e6, 1.0)
    >>> bool(s[1] > s[0] > s[2] == 0.0)
    True
    """
    theta_eq = equivalent_stress_angle(theta, theta_f, theta_r, theta_m)
    k, n = np.asarray(modulus, dtype=np.float64), np.asarray(exponent, dtype=np.float64)
    return np.asarray(k * rim_depth(theta_eq, theta_f, radius) ** n, dtype=np.float64)


def rim_depth(theta: ArrayLike, theta_f: ArrayLike, radius: float) -> Array:
    """Depth ``r (cos theta - cos theta_f)`` [m] of the rim point at ``theta`` below the soil surface.

    Written as ``r (versin theta_f - versin theta)`` with ``versin x = 2 sin^2(x/2)``, which keeps
    full relative precision when the sinkage is a tiny fraction of the radius. Never negative.

    Examples
    --------
    >>> theta_f = 2.0 * np.arcsin(np.sqrt(0.5e-9))  # sinkage 1e-9 of the radius
    >>> round(float(rim_depth(0.0, theta_f, 1.0)) / 1e-9, 12)
    1.0
    """
    versin_f = 2.0 * np.sin(0.5 * np.asarray(theta_f, dtype=np.float64)) ** 2
    versin = 2.0 * np.sin(0.5 * np.asarray(theta, dtype=np.float64)) ** 2
    return np.maximum(radius * (versin_f - versin), 0.0)


def shear_displacement_x(theta: ArrayLike, theta_f: ArrayLike, slip_ratio: ArrayLike, radius: float) -> Array:
    """Longitudinal shear displacement ``j_x = r(theta_f - theta - (1 - s)(sin theta_f - sin theta))`` [m]."""
    theta = np.asarray(theta, dtype=np.float64)
    return np.asarray(
        radius * (theta_f - theta - (1.0 - np.asarray(slip_ratio)) * (np.sin(theta_f) - np.sin(theta)))
    )


def shear_displacement_y(
    theta: ArrayLike, theta_f: ArrayLike, slip_ratio: ArrayLike, slip_angle: ArrayLike, radius: float
) -> Array:
    """Lateral soil shear displacement ``j_y = r(1 - s)(theta_f - theta) tan(beta)`` [m].

    ``|beta|`` is capped at :data:`MAX_ABS_SLIP_ANGLE` so a purely sideways wheel stays finite.
    """
    beta = np.clip(np.asarray(slip_angle, dtype=np.float64), -MAX_ABS_SLIP_ANGLE, MAX_ABS_SLIP_ANGLE)
    return np.asarray(radius * (1.0 - np.asarray(slip_ratio)) * (theta_f - np.asarray(theta)) * np.tan(beta))


def shear_stress(
    displacement: ArrayLike, modulus: ArrayLike, cohesion: ArrayLike, tan_phi: ArrayLike, sigma: ArrayLike
) -> Array:
    """Janosi-Hanamoto shear stress [Pa], eq. (24): ``(c + sigma tan phi)(1 - exp(-|j|/k)) sign(j)``.

    The sign form makes the stress follow the displacement also when braking (``j < 0``).

    Examples
    --------
    >>> shear_stress([-1.0, 0.0, 1.0], 0.1, 100.0, 0.0, 0.0).round(3).tolist()
    [-99.995, 0.0, 99.995]
    """
    j = np.asarray(displacement, dtype=np.float64)
    strength = np.asarray(cohesion) + np.asarray(sigma) * np.asarray(tan_phi)
    return np.asarray(-strength * np.expm1(-np.abs(j) / modulus) * np.sign(j))


def shear_moduli(
    soil: Soil,
    slip_angle: ArrayLike,
    slip_dependent: bool = False,
    coefficients: tuple[float, float, float, float] = (0.043, 0.036, 0.020, 0.013),
) -> tuple[Array, Array]:
    """Shear deformation moduli (k_x, k_y) [m]: the soil's constants, or JFR's slip-angle fit.

    With ``slip_dependent``: ``k_x = a_x |beta| + b_x``, ``k_y = a_y |beta| + b_y`` (beta in rad),
    ``coefficients = (a_x, b_x, a_y, b_y)``; ``|beta|`` keeps the side force odd in beta.
    """
    if not slip_dependent:
        return (
            np.asarray(soil.shear_modulus_x, dtype=np.float64),
            np.asarray(soil.shear_modulus_y, dtype=np.float64),
        )
    a_x, b_x, a_y, b_y = coefficients
    abs_beta = np.abs(np.asarray(slip_angle, dtype=np.float64))
    return a_x * abs_beta + b_x, a_y * abs_beta + b_y


def bulldozing_coefficients(friction_angle_rad: ArrayLike) -> tuple[Array, Array]:
    """Side-wall bulldozing coefficients (D1, D2) from the friction angle.

    ``X_c = 45 deg - phi/2``, ``D1 = cot X_c + tan(X_c + phi)``, ``D2 = cot X_c + cot^2 X_c tan phi``
    (``cot^2 X_c / cot phi`` written so that phi = 0 is finite).

    Examples
    --------
    >>> [round(float(d), 12) for d in bulldozing_coefficients(0.0)]
    [2.0, 1.0]
    """
    phi = np.asarray(friction_angle_rad, dtype=np.float64)
    x_c = 0.25 * np.pi - 0.5 * phi
    cot_xc = 1.0 / np.tan(x_c)
    return cot_xc + np.tan(x_c + phi), cot_xc + cot_xc**2 * np.tan(phi)


def bulldozing_resistance(
    depth: ArrayLike, cohesion: ArrayLike, weight_density: ArrayLike, d1: ArrayLike, d2: ArrayLike
) -> Array:
    """Bulldozing resistance per unit length of side wall [N/m]: ``D1 (c h + D2 rho g h^2 / 2)``."""
    h, c, rho_g, a, b = (np.asarray(v, dtype=np.float64) for v in (depth, cohesion, weight_density, d1, d2))
    return np.asarray(a * (c * h + 0.5 * b * rho_g * h**2))


def slip_direction(slip_angle: ArrayLike, ramp: float = 0.0) -> Array:
    """Direction factor in [-1, 1] of the bulldozing force: ``sign(beta)``, or a linear ramp.

    With ``ramp > 0`` [rad] the factor is ``clip(beta/ramp, -1, 1)``, removing the jump at beta = 0
    that a time-stepping rover would otherwise chatter on.
    """
    beta = np.asarray(slip_angle, dtype=np.float64)
    if ramp > 0.0:
        return np.clip(beta / ramp, -1.0, 1.0)
    return np.sign(beta)
