"""Exact derivatives of the ``ishigami-wheel`` model's forces in sinkage, slip ratio and slip angle.

A time-stepping rover with an implicit integrator needs ``d (fx, fy, fz, torque) / d (h, s, beta)``
of every wheel at every step. Forward differences cost three more evaluations of the model. This
module differentiates the model instead, in forward mode: one pass over the quadrature nodes
carries each intermediate quantity with its three partial derivatives, at about 1.4 times the
cost of one evaluation. :meth:`IshigamiWheelModel.force_derivatives
<uqmob_terramechanics.ishigami_model.IshigamiWheelModel.force_derivatives>` is the way in (the
optional part of the terrain-model protocol, :func:`uqmob_terramechanics.protocol.exact_force_derivatives`).

The arithmetic follows :func:`uqmob_terramechanics._kernel.wheel_forces` (the graded
Gauss-Legendre rule on each side of ``theta_m``, the mirrored rear stress, the bulldozing term)
operation by operation, so its force values equal the model's to round-off; the tests hold the two
together for every option of the model. :func:`prepare_force_derivatives` also checks it at run
time, on test states in the run's soils, and returns ``None`` (so the caller falls back to finite
differences) if a subclass has changed the forces. The derivatives are exact where the model is
smooth; at its kinks (the clip of ``theta_m``, a wheel at ``h = 2 r``) they are the one-sided
derivative of the branch the state is on.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np
import numpy.typing as npt

from uqmob_terramechanics._kernel import graded_gauss_legendre
from uqmob_terramechanics.protocol import ForceDerivatives, WheelState
from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel

if TYPE_CHECKING:  # the model imports this module when asked for derivatives
    from uqmob_terramechanics.ishigami_model import IshigamiWheelModel

Array = npt.NDArray[np.float64]

#: Rows of the per-state soil array, as in the terrain kernel.
SOIL_ROWS = (
    "cohesion",
    "friction_angle",
    "k_c",
    "k_phi",
    "density",
    "sinkage_exponent",
    "shear_modulus_x",
    "shear_modulus_y",
)


@numba.njit(cache=True, inline="always")
def _sign(x):  # type: ignore[no-untyped-def]
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@numba.njit(cache=True, inline="always")
def _shear(strength, strength_h, strength_s, j, j_h, j_s, j_b, k, k_b):  # type: ignore[no-untyped-def]
    """``tau = -strength expm1(-|j|/k) sign(j)`` and its derivatives in (h, s, beta)."""
    sign = _sign(j)
    e = math.expm1(-abs(j) / k)
    # sign(j)^2 = 1 folded in, so that the slope strength/k survives at j = 0.
    slope = strength * (e + 1.0) / k
    tau_h = -strength_h * e * sign + slope * j_h
    tau_s = -strength_s * e * sign + slope * j_s
    tau_b = slope * j_b - sign * slope * abs(j) * k_b / k
    return -strength * e * sign, tau_h, tau_s, tau_b


@numba.njit(cache=True)
def _one_state(q, sinkage, slip_ratio, slip_angle, soil, sample_of, params, nodes, weights, out, d_out):  # type: ignore[no-untyped-def]
    """:func:`forces_and_derivatives` of wheel state ``q``."""
    r = params[0]
    b = params[1]
    gravity = params[2]
    sinkage_ratio = params[3]
    a0 = params[4]
    a1 = params[5]
    bekker_form = params[6] != 0.0
    k_slip_dependent = params[7] != 0.0
    bulldozing = params[12] != 0.0
    ramp = params[13]
    max_abs = params[14]
    n_nodes = nodes.shape[0]
    h_in = sinkage[q]
    h = min(h_in, 2.0 * r)
    for a in range(4):
        out[q, a] = 0.0
        for d in range(3):
            d_out[q, a, d] = 0.0
    if h <= 0.0:
        return
    dh = 1.0 if h_in < 2.0 * r else 0.0
    s = slip_ratio[q]
    beta = min(max(slip_angle[q], -max_abs), max_abs)
    d_beta = 1.0 if abs(slip_angle[q]) <= max_abs else 0.0
    col = sample_of[q]
    c = soil[0, col]
    phi = soil[1, col] * (math.pi / 180.0)
    n = soil[5, col]

    theta_f = 2.0 * math.asin(math.sqrt(0.5 * h / r))
    sin_f = math.sin(theta_f)
    cos_f = math.cos(theta_f)
    # h = r (1 - cos theta_f): d theta_f / d h = 1 / (r sin theta_f); likewise lam h at theta_r.
    tf_h = dh / (r * sin_f) if dh != 0.0 else 0.0
    rear = 0.5 * sinkage_ratio * h / r
    theta_r = -2.0 * math.asin(math.sqrt(min(rear, 1.0)))
    tr_h = sinkage_ratio * dh / (r * math.sin(theta_r)) if (rear < 1.0 and theta_r != 0.0) else 0.0
    half_sin_f = math.sin(0.5 * theta_f)
    depth_f = 2.0 * r * half_sin_f * half_sin_f
    raw_m = (a0 + a1 * s) * theta_f
    theta_m = min(max(raw_m, theta_r), theta_f)
    if raw_m < theta_r:
        tm_h, tm_s = tr_h, 0.0
    elif raw_m > theta_f:
        tm_h, tm_s = tf_h, 0.0
    else:
        tm_h, tm_s = (a0 + a1 * s) * tf_h, a1 * theta_f
    sin_f_h = cos_f * tf_h
    span_f = theta_f - theta_m
    span_r = theta_m - theta_r
    span_f_h, span_f_s = tf_h - tm_h, -tm_s
    span_r_h, span_r_s = tm_h - tr_h, tm_s

    if bekker_form:
        modulus = soil[2, col] / b + soil[3, col]
    else:
        modulus = (c * soil[2, col] + soil[4, col] * gravity * b * soil[3, col]) / b**n
    tan_phi = math.tan(phi)
    if k_slip_dependent:
        abs_beta = abs(beta)
        kx = params[8] * abs_beta + params[9]
        ky = params[10] * abs_beta + params[11]
        kx_b = params[8] * _sign(beta) * d_beta
        ky_b = params[10] * _sign(beta) * d_beta
    else:
        kx = soil[6, col]
        ky = soil[7, col]
        kx_b = ky_b = 0.0
    one_minus_s = 1.0 - s
    tan_beta = math.tan(beta)
    lateral = r * one_minus_s * tan_beta
    lateral_s = -r * tan_beta
    lateral_b = r * one_minus_s * (1.0 + tan_beta * tan_beta) * d_beta

    direction_b = 0.0
    if bulldozing:
        x_c = 0.25 * math.pi - 0.5 * phi
        cot_xc = 1.0 / math.tan(x_c)
        d1 = cot_xc + math.tan(x_c + phi)
        d2 = cot_xc + cot_xc * cot_xc * tan_phi
        rho_g = soil[4, col] * gravity
        if ramp > 0.0:
            direction = min(max(beta / ramp, -1.0), 1.0)
            if abs(beta) < ramp:
                direction_b = d_beta / ramp
        else:
            direction = _sign(beta)
    else:
        d1 = 0.0
        d2 = 0.0
        rho_g = 0.0
        direction = 0.0

    # Sums of fx, fz, torque, fy (shear) and bulldozing, with their tangents.
    fx = fx_h = fx_s = fx_b = 0.0
    fz = fz_h = fz_s = fz_b = 0.0
    tx = tx_h = tx_s = tx_b = 0.0
    ty = ty_h = ty_s = ty_b = 0.0
    rb_sum = rb_sum_h = rb_sum_s = 0.0
    sigma = sigma_h = sigma_s = 0.0
    strength = strength_h = strength_s = 0.0
    for i in range(n_nodes):
        for side in range(2):
            if side == 0:  # front node i; its normal stress is also rear node i's
                theta = theta_f - span_f * nodes[i]
                theta_h = tf_h - span_f_h * nodes[i]
                theta_s = -span_f_s * nodes[i]
                wgt = span_f * weights[i]
                wgt_h, wgt_s = span_f_h * weights[i], span_f_s * weights[i]
            else:
                theta = theta_r + span_r * nodes[i]
                theta_h = tr_h + span_r_h * nodes[i]
                theta_s = span_r_s * nodes[i]
                wgt = span_r * weights[i]
                wgt_h, wgt_s = span_r_h * weights[i], span_r_s * weights[i]
            cos_t = math.cos(theta)
            sin_t = math.sin(theta)
            depth = depth_h = depth_s = 0.0
            if side == 0 or bulldozing:
                depth = max(depth_f - r * sin_t * sin_t / max(1.0 + cos_t, 1e-300), 0.0)
                if depth > 0.0:  # depth = r (cos theta - cos theta_f)
                    depth_h = r * (sin_f * tf_h - sin_t * theta_h)
                    depth_s = -r * sin_t * theta_s
            if side == 0:
                if n == 1.0:
                    sigma = modulus * depth
                    sigma_h, sigma_s = modulus * depth_h, modulus * depth_s
                else:
                    sigma = modulus * depth**n
                    ratio = n * sigma / depth if depth > 0.0 else 0.0
                    sigma_h, sigma_s = ratio * depth_h, ratio * depth_s
                strength = c + sigma * tan_phi
                strength_h, strength_s = sigma_h * tan_phi, sigma_s * tan_phi
            arc = theta_f - theta
            chord = sin_f - sin_t
            jx = r * (arc - one_minus_s * chord)
            jx_h = r * (tf_h - theta_h - one_minus_s * (sin_f_h - cos_t * theta_h))
            jx_s = r * (-theta_s + chord + one_minus_s * cos_t * theta_s)
            jy = lateral * arc
            jy_h = lateral * (tf_h - theta_h)
            jy_s = lateral_s * arc - lateral * theta_s
            jy_b = lateral_b * arc
            tau_x, tau_x_h, tau_x_s, tau_x_b = _shear(
                strength, strength_h, strength_s, jx, jx_h, jx_s, 0.0, kx, kx_b
            )
            tau_y, tau_y_h, tau_y_s, tau_y_b = _shear(
                strength, strength_h, strength_s, jy, jy_h, jy_s, jy_b, ky, ky_b
            )
            term_x = tau_x * cos_t - sigma * sin_t
            term_z = tau_x * sin_t + sigma * cos_t
            # d cos = -sin d theta, d sin = cos d theta
            term_x_h = tau_x_h * cos_t - tau_x * sin_t * theta_h - sigma_h * sin_t - sigma * cos_t * theta_h
            term_x_s = tau_x_s * cos_t - tau_x * sin_t * theta_s - sigma_s * sin_t - sigma * cos_t * theta_s
            term_z_h = tau_x_h * sin_t + tau_x * cos_t * theta_h + sigma_h * cos_t - sigma * sin_t * theta_h
            term_z_s = tau_x_s * sin_t + tau_x * cos_t * theta_s + sigma_s * cos_t - sigma * sin_t * theta_s
            fx += wgt * term_x
            fx_h += wgt_h * term_x + wgt * term_x_h
            fx_s += wgt_s * term_x + wgt * term_x_s
            fx_b += wgt * tau_x_b * cos_t
            fz += wgt * term_z
            fz_h += wgt_h * term_z + wgt * term_z_h
            fz_s += wgt_s * term_z + wgt * term_z_s
            fz_b += wgt * tau_x_b * sin_t
            tx += wgt * tau_x
            tx_h += wgt_h * tau_x + wgt * tau_x_h
            tx_s += wgt_s * tau_x + wgt * tau_x_s
            tx_b += wgt * tau_x_b
            ty += wgt * tau_y
            ty_h += wgt_h * tau_y + wgt * tau_y_h
            ty_s += wgt_s * tau_y + wgt * tau_y_s
            ty_b += wgt * tau_y_b
            if bulldozing:
                rb = d1 * (c * depth + 0.5 * d2 * rho_g * depth * depth)
                rb_d = d1 * (c + d2 * rho_g * depth)
                lever = r - depth * cos_t
                rb_sum += wgt * rb * lever
                lever_h = -depth_h * cos_t + depth * sin_t * theta_h
                lever_s = -depth_s * cos_t + depth * sin_t * theta_s
                rb_sum_h += wgt_h * rb * lever + wgt * (rb_d * depth_h * lever + rb * lever_h)
                rb_sum_s += wgt_s * rb * lever + wgt * (rb_d * depth_s * lever + rb * lever_s)

    rb_scale = r * b
    out[q, 0] = rb_scale * fx
    out[q, 2] = rb_scale * fz
    out[q, 3] = r * r * b * tx
    out[q, 1] = 0.0 - (rb_scale * ty + direction * rb_sum)
    d_out[q, 0, 0], d_out[q, 0, 1], d_out[q, 0, 2] = rb_scale * fx_h, rb_scale * fx_s, rb_scale * fx_b
    d_out[q, 2, 0], d_out[q, 2, 1], d_out[q, 2, 2] = rb_scale * fz_h, rb_scale * fz_s, rb_scale * fz_b
    d_out[q, 3, 0], d_out[q, 3, 1], d_out[q, 3, 2] = r * r * b * tx_h, r * r * b * tx_s, r * r * b * tx_b
    d_out[q, 1, 0] = -(rb_scale * ty_h + direction * rb_sum_h)
    d_out[q, 1, 1] = -(rb_scale * ty_s + direction * rb_sum_s)
    d_out[q, 1, 2] = -(rb_scale * ty_b + direction_b * rb_sum)


@numba.njit(cache=True)
def forces_and_derivatives(
    sinkage, slip_ratio, slip_angle, soil, sample_of, params, nodes, weights, out, d_out
):  # type: ignore[no-untyped-def]
    """Forces ``out`` (m, 4) and ``d_out`` (m, 4, 3) of ``m`` wheel states (flat arrays).

    ``soil`` is (8, n_soils) in :data:`SOIL_ROWS` order and ``sample_of`` (m,) the soil column of
    each state; ``params``, ``nodes``, ``weights`` those of the terrain kernel
    (the model's ``_params``). Tangents are carried as scalars, suffixed ``_h``, ``_s``, ``_b``
    for sinkage, slip ratio and slip angle, and only where they can be non-zero (the contact
    angles, say, do not depend on the slip angle).
    """
    for q in range(sinkage.shape[0]):
        _one_state(q, sinkage, slip_ratio, slip_angle, soil, sample_of, params, nodes, weights, out, d_out)


@numba.njit(parallel=True, cache=True)
def forces_and_derivatives_parallel(
    sinkage, slip_ratio, slip_angle, soil, sample_of, params, nodes, weights, out, d_out
):  # type: ignore[no-untyped-def]
    """:func:`forces_and_derivatives` with the states split over numba's threads."""
    for q in numba.prange(sinkage.shape[0]):
        # prange's index is unsigned: cast it so that _one_state is the serial kernel's compiled one
        _one_state(
            np.int64(q), sinkage, slip_ratio, slip_angle, soil, sample_of, params, nodes, weights, out, d_out
        )


def prepare_force_derivatives(
    model: IshigamiWheelModel, soil: Soil, wheel: Wheel, shape: tuple[int, int]
) -> ForceDerivatives | None:
    """Forces and exact derivatives of ``model`` for states of ``shape`` = (samples, wheels), or None.

    ``soil`` holds per-sample fields of shape (samples, 1) or scalars. None if the kernel does not
    reproduce ``model.forces`` to 1e-12 (relative to the largest force) on test states in these
    soils: a subclass that changed the forces.

    Examples
    --------
    >>> from uqmob_terramechanics.registry import load_terrain_model
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> model = load_terrain_model("ishigami-wheel", nodes=3)
    >>> derivatives = prepare_force_derivatives(model, get_soil("lunar-simulant"), PAPER_WHEEL, (1, 4))
    >>> h, s, beta = np.full((1, 4), 1e-3), np.full((1, 4), 0.2), np.full((1, 4), -0.3)
    >>> forces, d = np.empty((1, 4, 4)), np.empty((1, 4, 4, 3))
    >>> derivatives(h, s, beta, forces, d)
    >>> bool(d[0, 0, 2, 0] > 0)  # the normal force grows with sinkage
    True
    """
    n, wheels = shape
    columns = np.empty((len(SOIL_ROWS), n))
    for row, name in enumerate(SOIL_ROWS):
        columns[row] = np.broadcast_to(np.asarray(getattr(soil, name), dtype=np.float64).reshape(-1), (n,))
    params = model._params(wheel, soil)  # the force kernel's constants, in its layout
    nodes, weights = (np.ascontiguousarray(a) for a in graded_gauss_legendre(model.nodes))

    def evaluator(per_sample: int) -> ForceDerivatives:
        sample_of = np.repeat(np.arange(n, dtype=np.int64), per_sample)

        def derivatives(h: Array, s: Array, beta: Array, out: Array, d_out: Array) -> None:
            # The model's own rule for when numba's thread pool is worth waking.
            parallel = h.size >= model.parallel_min_states
            (forces_and_derivatives_parallel if parallel else forces_and_derivatives)(
                np.ascontiguousarray(h).reshape(-1),
                np.ascontiguousarray(s).reshape(-1),
                np.ascontiguousarray(beta).reshape(-1),
                columns,
                sample_of,
                params,
                nodes,
                weights,
                out.reshape(-1, 4),
                d_out.reshape(-1, 4, 3),
            )

        return derivatives

    # The check, whatever the number of wheels: every sample's soil on driving, braking, sliding and
    # deep states, where each force component and the bulldozing term are well away from zero.
    probes = np.array([[1e-4, 0.0, 0.0], [1e-3, 0.35, -0.4], [5e-3, -0.4, 0.2], [0.02, 0.9, -1.2]])
    h, s, beta = (np.broadcast_to(probes[:, j], (n, len(probes))) for j in range(3))
    forces, d = np.empty((n, len(probes), 4)), np.empty((n, len(probes), 4, 3))
    evaluator(len(probes))(h, s, beta, forces, d)
    expected = model.forces(WheelState(h, s, beta), soil, wheel).as_array()
    scale = np.abs(expected).max(axis=(1, 2), keepdims=True)
    if not (np.abs(forces - expected) <= 1e-12 * scale).all() or not np.isfinite(d).all():
        return None
    derivatives = evaluator(wheels)
    return derivatives
