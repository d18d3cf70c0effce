"""The compiled fast path of the Ishigami wheel model: one fused loop per wheel state.

Same mathematics as the numpy path of :mod:`uqmob_terramechanics.ishigami_model` (which is built
from :mod:`uqmob_terramechanics.contact`), rearranged to do less work per node:

- the rear region's stress law is the front one mirrored (eq. 23 maps ``[theta_r, theta_m]``
  linearly onto ``[theta_f, theta_m]``), and the Gauss-Legendre rule is symmetric, so front node
  ``i`` and rear node ``n-1-i`` share one normal stress: one power per node pair, none for n = 1;
- per-wheel constants (tan phi, tan beta, the bulldozing coefficients, sin theta_f) are computed
  once per wheel, not per node;
- all four outputs are accumulated in the same pass, in parallel over wheel states.

The tests hold this kernel to the numpy path at 1e-12 relative.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(parallel=True, cache=True, fastmath=False)
def ishigami_forces_kernel(
    sinkage,
    slip_ratio,
    slip_angle,
    cohesion,
    friction_angle_deg,
    k_c,
    k_phi,
    density,
    exponent,
    shear_modulus_x,
    shear_modulus_y,
    radius,
    width,
    gravity,
    sinkage_ratio,
    theta_m_a0,
    theta_m_a1,
    bekker_form,
    k_slip_dependent,
    k_coefficients,
    bulldozing,
    bulldozing_ramp,
    max_abs_slip_angle,
    nodes,
    weights,
    fx,
    fy,
    fz,
    torque,
):
    """Fill ``fx, fy, fz, torque`` (1-D, one entry per wheel state) from 1-D input arrays."""
    n_states = sinkage.shape[0]
    n_nodes = nodes.shape[0]
    r = radius
    b = width
    for k in numba.prange(n_states):
        h = min(sinkage[k], 2.0 * r)
        if h <= 0.0:  # no contact
            fx[k] = 0.0
            fy[k] = 0.0
            fz[k] = 0.0
            torque[k] = 0.0
            continue
        s = slip_ratio[k]
        beta = min(max(slip_angle[k], -max_abs_slip_angle), max_abs_slip_angle)
        c = cohesion[k]
        phi = friction_angle_deg[k] * (math.pi / 180.0)
        n = exponent[k]

        # arccos(1 - x) = 2 arcsin(sqrt(x/2)): no cancellation at micrometre sinkage.
        theta_f = 2.0 * math.asin(math.sqrt(0.5 * h / r))
        theta_r = -2.0 * math.asin(math.sqrt(min(0.5 * sinkage_ratio * h / r, 1.0)))
        # Rim depth r(cos theta - cos theta_f) = r(versin theta_f - versin theta), with
        # versin theta = sin^2 / (1 + cos) at the nodes (interior, so 1 + cos > 0): no cancellation.
        half_sin_f = math.sin(0.5 * theta_f)
        depth_f = 2.0 * r * half_sin_f * half_sin_f
        theta_m = min(max((theta_m_a0 + theta_m_a1 * s) * theta_f, theta_r), theta_f)
        sin_f = math.sin(theta_f)
        half_f = 0.5 * (theta_f - theta_m)
        half_r = 0.5 * (theta_m - theta_r)

        if bekker_form:
            modulus = k_c[k] / b + k_phi[k]
        else:
            modulus = (c * k_c[k] + density[k] * gravity * b * k_phi[k]) / b**n
        tan_phi = math.tan(phi)
        if k_slip_dependent:
            abs_beta = abs(beta)
            kx = k_coefficients[0] * abs_beta + k_coefficients[1]
            ky = k_coefficients[2] * abs_beta + k_coefficients[3]
        else:
            kx = shear_modulus_x[k]
            ky = shear_modulus_y[k]
        one_minus_s = 1.0 - s
        tan_beta = math.tan(beta)
        lateral_j_per_angle = r * one_minus_s * tan_beta

        if bulldozing:
            x_c = 0.25 * math.pi - 0.5 * phi
            cot_xc = 1.0 / math.tan(x_c)
            d1 = cot_xc + math.tan(x_c + phi)
            d2 = cot_xc + cot_xc * cot_xc * tan_phi
            rho_g = density[k] * gravity
            if bulldozing_ramp > 0.0:
                direction = min(max(beta / bulldozing_ramp, -1.0), 1.0)
            else:
                direction = 1.0 if beta > 0.0 else (-1.0 if beta < 0.0 else 0.0)
        else:
            d1 = 0.0
            d2 = 0.0
            rho_g = 0.0
            direction = 0.0

        sum_fx = 0.0
        sum_fz = 0.0
        sum_tx = 0.0
        sum_ty = 0.0
        sum_rb = 0.0
        for i in range(n_nodes):
            # Front node i; its normal stress is also that of rear node n-1-i.
            theta = theta_m + half_f * (1.0 + nodes[i])
            cos_t = math.cos(theta)
            sin_t = math.sin(theta)
            depth = max(depth_f - r * sin_t * sin_t / (1.0 + cos_t), 0.0)
            sigma = modulus * depth if n == 1.0 else modulus * depth**n
            strength = c + sigma * tan_phi
            wgt = half_f * weights[i]
            jx = r * (theta_f - theta - one_minus_s * (sin_f - sin_t))
            jy = lateral_j_per_angle * (theta_f - theta)
            tau_x = -strength * math.expm1(-abs(jx) / kx) * (1.0 if jx > 0.0 else (-1.0 if jx < 0.0 else 0.0))
            tau_y = -strength * math.expm1(-abs(jy) / ky) * (1.0 if jy > 0.0 else (-1.0 if jy < 0.0 else 0.0))
            sum_fx += wgt * (tau_x * cos_t - sigma * sin_t)
            sum_fz += wgt * (tau_x * sin_t + sigma * cos_t)
            sum_tx += wgt * tau_x
            sum_ty += wgt * tau_y
            if bulldozing:
                rb = d1 * (c * depth + 0.5 * d2 * rho_g * depth * depth)
                sum_rb += wgt * rb * (r - depth * cos_t)

            # Rear node n-1-i (the rule is symmetric: same weight, mirrored abscissa).
            theta = theta_r + half_r * (1.0 - nodes[i])
            cos_t = math.cos(theta)
            sin_t = math.sin(theta)
            wgt = half_r * weights[i]
            jx = r * (theta_f - theta - one_minus_s * (sin_f - sin_t))
            jy = lateral_j_per_angle * (theta_f - theta)
            tau_x = -strength * math.expm1(-abs(jx) / kx) * (1.0 if jx > 0.0 else (-1.0 if jx < 0.0 else 0.0))
            tau_y = -strength * math.expm1(-abs(jy) / ky) * (1.0 if jy > 0.0 else (-1.0 if jy < 0.0 else 0.0))
            sum_fx += wgt * (tau_x * cos_t - sigma * sin_t)
            sum_fz += wgt * (tau_x * sin_t + sigma * cos_t)
            sum_tx += wgt * tau_x
            sum_ty += wgt * tau_y
            if bulldozing:
                depth = max(depth_f - r * sin_t * sin_t / (1.0 + cos_t), 0.0)
                rb = d1 * (c * depth + 0.5 * d2 * rho_g * depth * depth)
                sum_rb += wgt * rb * (r - depth * cos_t)

        fx[k] = r * b * sum_fx
        fz[k] = r * b * sum_fz
        torque[k] = r * r * b * sum_tx
        fy[k] = 0.0 - (r * b * sum_ty + direction * sum_rb)  # 0.0 - x: no negative zero


def symmetric_gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1], made exactly symmetric (``x[i] = -x[n-1-i]``)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x - x[::-1]), 0.5 * (w + w[::-1])
