"""The compiled fast path of the Ishigami wheel model: one fused loop per wheel state.

Same mathematics as the numpy path of :mod:`uqmob_terramechanics.ishigami_model` (which is built
from :mod:`uqmob_terramechanics.contact`), rearranged to do less work per node:

- the rear region's stress law is the front one mirrored (eq. 23 maps ``[theta_r, theta_m]``
  linearly onto ``[theta_f, theta_m]``), and both intervals use the same graded rule measured from
  their zero-stress end (``theta_f`` in front, ``theta_r`` behind), so front node ``i`` and rear
  node ``i`` share one normal stress: one power per node pair, none for n = 1;
- per-wheel constants (tan phi, tan beta, the bulldozing coefficients, sin theta_f) are computed
  once per wheel, not per node;
- all four outputs are accumulated in the same pass;
- inputs arrive packed in one (rows, states) array and the constants in one vector, so a call
  costs a few microseconds of dispatch; :func:`forces_parallel` splits large batches over numba's
  threads, :func:`forces_serial` runs small ones without waking the thread pool.

The tests hold this kernel to the numpy path at 1e-12 relative.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Layout of the packed inputs: one row per per-state quantity, one column per wheel state.
STATE_ROWS = (
    "sinkage",
    "slip_ratio",
    "slip_angle",
    "cohesion",
    "friction_angle",
    "k_c",
    "k_phi",
    "density",
    "sinkage_exponent",
    "shear_modulus_x",
    "shear_modulus_y",
)
# Layout of the model/wheel constants vector.
PARAMS = (
    "radius",
    "width",
    "gravity",
    "sinkage_ratio",
    "theta_m_a0",
    "theta_m_a1",
    "bekker_form",
    "k_slip_dependent",
    "k_ax",
    "k_bx",
    "k_ay",
    "k_by",
    "bulldozing",
    "bulldozing_ramp",
    "max_abs_slip_angle",
)


@numba.njit(cache=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@numba.njit(cache=True)
def wheel_forces(state, params, nodes, weights, out, k):
    """Forces of wheel state ``k`` (column of ``state``) into column ``k`` of ``out`` (fx, fy, fz, torque).

    ``nodes``, ``weights`` are the graded rule of :func:`graded_gauss_legendre` on [0, 1]: the
    front node is ``theta_f - (theta_f - theta_m) nodes[i]``, the rear one
    ``theta_r + (theta_m - theta_r) nodes[i]``, each with weight ``span * weights[i]``.
    """
    r = params[0]
    b = params[1]
    gravity = params[2]
    sinkage_ratio = params[3]
    theta_m_a0 = params[4]
    theta_m_a1 = params[5]
    bekker_form = params[6] != 0.0
    k_slip_dependent = params[7] != 0.0
    bulldozing = params[12] != 0.0
    bulldozing_ramp = params[13]
    max_abs_slip_angle = params[14]
    n_nodes = nodes.shape[0]

    h = min(state[0, k], 2.0 * r)
    if h <= 0.0:  # no contact
        out[0, k] = 0.0
        out[1, k] = 0.0
        out[2, k] = 0.0
        out[3, k] = 0.0
        return
    s = state[1, k]
    beta = min(max(state[2, k], -max_abs_slip_angle), max_abs_slip_angle)
    c = state[3, k]
    phi = state[4, k] * (math.pi / 180.0)
    n = state[8, k]

    # arccos(1 - x) = 2 arcsin(sqrt(x/2)): no cancellation at micrometre sinkage.
    theta_f = 2.0 * math.asin(math.sqrt(0.5 * h / r))
    theta_r = -2.0 * math.asin(math.sqrt(min(0.5 * sinkage_ratio * h / r, 1.0)))
    # Rim depth r(cos theta - cos theta_f) = r(versin theta_f - versin theta), with
    # versin theta = sin^2 / (1 + cos) at the nodes: no cancellation. 1 + cos = 0 only at a node on
    # theta = +-pi (an interval of zero length at two radii of sinkage), where the depth is 0.
    half_sin_f = math.sin(0.5 * theta_f)
    depth_f = 2.0 * r * half_sin_f * half_sin_f
    theta_m = min(max((theta_m_a0 + theta_m_a1 * s) * theta_f, theta_r), theta_f)
    sin_f = math.sin(theta_f)
    span_f = theta_f - theta_m
    span_r = theta_m - theta_r

    if bekker_form:
        modulus = state[5, k] / b + state[6, k]
    else:
        modulus = (c * state[5, k] + state[7, k] * gravity * b * state[6, k]) / b**n
    tan_phi = math.tan(phi)
    if k_slip_dependent:
        abs_beta = abs(beta)
        kx = params[8] * abs_beta + params[9]
        ky = params[10] * abs_beta + params[11]
    else:
        kx = state[9, k]
        ky = state[10, k]
    one_minus_s = 1.0 - s
    tan_beta = math.tan(beta)
    lateral_j_per_angle = r * one_minus_s * tan_beta

    if bulldozing:
        x_c = 0.25 * math.pi - 0.5 * phi
        cot_xc = 1.0 / math.tan(x_c)
        d1 = cot_xc + math.tan(x_c + phi)
        d2 = cot_xc + cot_xc * cot_xc * tan_phi
        rho_g = state[7, k] * gravity
        if bulldozing_ramp > 0.0:
            direction = min(max(beta / bulldozing_ramp, -1.0), 1.0)
        else:
            direction = _sign(beta)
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
        # Front node i; its normal stress is also that of rear node i.
        theta = theta_f - span_f * nodes[i]
        cos_t = math.cos(theta)
        sin_t = math.sin(theta)
        depth = max(depth_f - r * sin_t * sin_t / max(1.0 + cos_t, 1e-300), 0.0)
        sigma = modulus * depth if n == 1.0 else modulus * depth**n
        strength = c + sigma * tan_phi
        wgt = span_f * weights[i]
        jx = r * (theta_f - theta - one_minus_s * (sin_f - sin_t))
        jy = lateral_j_per_angle * (theta_f - theta)
        tau_x = -strength * math.expm1(-abs(jx) / kx) * _sign(jx)
        tau_y = -strength * math.expm1(-abs(jy) / ky) * _sign(jy)
        sum_fx += wgt * (tau_x * cos_t - sigma * sin_t)
        sum_fz += wgt * (tau_x * sin_t + sigma * cos_t)
        sum_tx += wgt * tau_x
        sum_ty += wgt * tau_y
        if bulldozing:
            rb = d1 * (c * depth + 0.5 * d2 * rho_g * depth * depth)
            sum_rb += wgt * rb * (r - depth * cos_t)

        # Rear node i, the same distance (in the rule's variable) from theta_r.
        theta = theta_r + span_r * nodes[i]
        cos_t = math.cos(theta)
        sin_t = math.sin(theta)
        wgt = span_r * weights[i]
        jx = r * (theta_f - theta - one_minus_s * (sin_f - sin_t))
        jy = lateral_j_per_angle * (theta_f - theta)
        tau_x = -strength * math.expm1(-abs(jx) / kx) * _sign(jx)
        tau_y = -strength * math.expm1(-abs(jy) / ky) * _sign(jy)
        sum_fx += wgt * (tau_x * cos_t - sigma * sin_t)
        sum_fz += wgt * (tau_x * sin_t + sigma * cos_t)
        sum_tx += wgt * tau_x
        sum_ty += wgt * tau_y
        if bulldozing:
            depth = max(depth_f - r * sin_t * sin_t / max(1.0 + cos_t, 1e-300), 0.0)
            rb = d1 * (c * depth + 0.5 * d2 * rho_g * depth * depth)
            sum_rb += wgt * rb * (r - depth * cos_t)

    out[0, k] = r * b * sum_fx
    out[2, k] = r * b * sum_fz
    out[3, k] = r * r * b * sum_tx
    out[1, k] = 0.0 - (r * b * sum_ty + direction * sum_rb)  # 0.0 - x: no negative zero


@numba.njit(cache=True)
def forces_serial(state, params, nodes, weights, out):
    """All wheel states in one thread (small batches: no thread wake-up cost)."""
    for k in range(state.shape[1]):
        wheel_forces(state, params, nodes, weights, out, k)


@numba.njit(parallel=True, cache=True)
def forces_parallel(state, params, nodes, weights, out):
    """All wheel states, split over numba's threads."""
    for k in numba.prange(state.shape[1]):
        # prange's index is unsigned: cast it so that wheel_forces is forces_serial's compiled one
        wheel_forces(state, params, nodes, weights, out, np.int64(k))


def symmetric_gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1], made exactly symmetric (``x[i] = -x[n-1-i]``)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x - x[::-1]), 0.5 * (w + w[::-1])


def graded_gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n-point Gauss-Legendre rule for ``int_0^1 f(t) dt`` after the substitution ``t = u^2``.

    Returns nodes ``t_i = u_i^2`` and weights ``2 u_i w_i`` with ``(u_i, w_i)`` Gauss-Legendre on
    [0, 1]. An integrand that behaves like ``t^n`` at ``t = 0`` becomes ``u^(2n+1)`` times a smooth
    function, so the error falls like ``N^-(4n+4)`` instead of ``N^-(2n+2)``; smooth integrands stay
    exponentially convergent. Ascending in t.
    """
    x, w = symmetric_gauss_legendre(n)
    u = 0.5 * (1.0 + x)
    return u * u, u * w
