"""Exact derivatives of the ``ishigami-wheel`` model's forces in sinkage, slip ratio and slip angle.

The semi-implicit integrator needs ``d (fx, fy, fz, torque) / d (h, s, beta)`` of every wheel at
every step. Forward differences cost three more evaluations of the terrain model (on a stacked
batch, see :mod:`uqmob_numpy_rover.wheel_contact`), three quarters of a step's terrain work at
three Gauss-Legendre nodes. This module differentiates the model instead, in forward mode: one
pass over the quadrature nodes carries each intermediate quantity with its three partial
derivatives, at about the cost of two evaluations.

The arithmetic follows :func:`uqmob_terramechanics._kernel.wheel_forces` (the graded
Gauss-Legendre rule on each side of ``theta_m``, the mirrored rear stress, the bulldozing term)
operation by operation, so its force values equal the model's to round-off. That equality is the
guard against the two drifting apart: :func:`analytic_derivatives` returns ``None`` (and the rover
falls back to finite differences) unless the model is an
:class:`~uqmob_terramechanics.ishigami_model.IshigamiWheelModel` whose values this kernel
reproduces to 1e-12 on a set of test states in the run's soils. The derivatives are exact where
the model is smooth; at its kinks (the clip of ``theta_m``, a wheel at ``h = 2 r``) they are the
one-sided derivative of the branch the state is on.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
import numpy.typing as npt

from uqmob_terramechanics.contact import MAX_ABS_SLIP_ANGLE
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel, graded_gauss_legendre
from uqmob_terramechanics.protocol import TerrainModel, WheelState
from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel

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

#: ``f(sinkage, slip_ratio, slip_angle, forces_out, derivatives_out)`` for states of shape (n, 4):
#: forces (n, 4, 4) and their derivatives (n, 4, 4, 3) in (h, s, beta).
Derivatives = Callable[[Array, Array, Array, Array, Array], None]


@numba.njit(cache=True)
def _sign(x):  # type: ignore[no-untyped-def]
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@numba.njit(cache=True)
def _shear(strength, d_strength, j, d_j, k, d_k, d_out):  # type: ignore[no-untyped-def]
    """``tau = -strength expm1(-|j|/k) sign(j)`` and its derivatives (into ``d_out``)."""
    sign = _sign(j)
    e = math.expm1(-abs(j) / k)
    decay = e + 1.0
    for d in range(3):
        # sign(j)^2 = 1 folded in, so that the slope strength/k survives at j = 0.
        d_out[d] = (
            -d_strength[d] * e * sign
            + strength * decay * d_j[d] / k
            - strength * sign * decay * abs(j) * d_k[d] / (k * k)
        )
    return -strength * e * sign


@numba.njit(cache=True)
def forces_and_derivatives(
    sinkage, slip_ratio, slip_angle, soil, sample_of, params, nodes, weights, out, d_out
):  # type: ignore[no-untyped-def]
    """Forces ``out`` (m, 4) and ``d_out`` (m, 4, 3) of ``m`` wheel states (flat arrays).

    ``soil`` is (8, n_soils) in :data:`SOIL_ROWS` order and ``sample_of`` (m,) the soil column of
    each state; ``params``, ``nodes``, ``weights`` those of the terrain kernel
    (:func:`model_parameters`).
    """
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
    d_tf = np.empty(3)
    d_tr = np.empty(3)
    d_tm = np.empty(3)
    d_sin_f = np.empty(3)
    d_span_f = np.empty(3)
    d_span_r = np.empty(3)
    d_oms = np.empty(3)
    d_lat = np.empty(3)
    d_kx = np.empty(3)
    d_ky = np.empty(3)
    d_dir = np.empty(3)
    d_theta = np.empty(3)
    d_depth = np.empty(3)
    d_sigma = np.empty(3)
    d_strength = np.empty(3)
    d_jx = np.empty(3)
    d_jy = np.empty(3)
    d_tx = np.empty(3)
    d_ty = np.empty(3)
    sums = np.empty(5)
    d_sums = np.empty((5, 3))
    for q in range(sinkage.shape[0]):
        h_in = sinkage[q]
        h = min(h_in, 2.0 * r)
        for a in range(4):
            out[q, a] = 0.0
            for d in range(3):
                d_out[q, a, d] = 0.0
        if h <= 0.0:
            continue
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
        # h = r (1 - cos theta_f): d theta_f / d h = 1 / (r sin theta_f).
        d_tf[0] = dh / (r * sin_f) if dh != 0.0 else 0.0
        d_tf[1] = d_tf[2] = 0.0
        rear = 0.5 * sinkage_ratio * h / r
        theta_r = -2.0 * math.asin(math.sqrt(min(rear, 1.0)))
        d_tr[1] = d_tr[2] = 0.0
        d_tr[0] = sinkage_ratio * dh / (r * math.sin(theta_r)) if (rear < 1.0 and theta_r != 0.0) else 0.0
        half_sin_f = math.sin(0.5 * theta_f)
        depth_f = 2.0 * r * half_sin_f * half_sin_f
        raw_m = (a0 + a1 * s) * theta_f
        theta_m = min(max(raw_m, theta_r), theta_f)
        if raw_m < theta_r:
            for d in range(3):
                d_tm[d] = d_tr[d]
        elif raw_m > theta_f:
            for d in range(3):
                d_tm[d] = d_tf[d]
        else:
            d_tm[0] = (a0 + a1 * s) * d_tf[0]
            d_tm[1] = a1 * theta_f
            d_tm[2] = 0.0
        cos_f = math.cos(theta_f)
        span_f = theta_f - theta_m
        span_r = theta_m - theta_r
        for d in range(3):
            d_sin_f[d] = cos_f * d_tf[d]
            d_span_f[d] = d_tf[d] - d_tm[d]
            d_span_r[d] = d_tm[d] - d_tr[d]

        if bekker_form:
            modulus = soil[2, col] / b + soil[3, col]
        else:
            modulus = (c * soil[2, col] + soil[4, col] * gravity * b * soil[3, col]) / b**n
        tan_phi = math.tan(phi)
        d_kx[0] = d_kx[1] = d_kx[2] = 0.0
        d_ky[0] = d_ky[1] = d_ky[2] = 0.0
        if k_slip_dependent:
            abs_beta = abs(beta)
            kx = params[8] * abs_beta + params[9]
            ky = params[10] * abs_beta + params[11]
            d_kx[2] = params[8] * _sign(beta) * d_beta
            d_ky[2] = params[10] * _sign(beta) * d_beta
        else:
            kx = soil[6, col]
            ky = soil[7, col]
        one_minus_s = 1.0 - s
        d_oms[0], d_oms[1], d_oms[2] = 0.0, -1.0, 0.0
        tan_beta = math.tan(beta)
        lateral = r * one_minus_s * tan_beta
        d_lat[0] = 0.0
        d_lat[1] = -r * tan_beta
        d_lat[2] = r * one_minus_s * (1.0 + tan_beta * tan_beta) * d_beta

        d_dir[0] = d_dir[1] = d_dir[2] = 0.0
        if bulldozing:
            x_c = 0.25 * math.pi - 0.5 * phi
            cot_xc = 1.0 / math.tan(x_c)
            d1 = cot_xc + math.tan(x_c + phi)
            d2 = cot_xc + cot_xc * cot_xc * tan_phi
            rho_g = soil[4, col] * gravity
            if ramp > 0.0:
                direction = min(max(beta / ramp, -1.0), 1.0)
                if abs(beta) < ramp:
                    d_dir[2] = d_beta / ramp
            else:
                direction = _sign(beta)
        else:
            d1 = 0.0
            d2 = 0.0
            rho_g = 0.0
            direction = 0.0

        for a in range(5):
            sums[a] = 0.0
            for d in range(3):
                d_sums[a, d] = 0.0
        for i in range(n_nodes):
            for side in range(2):
                if side == 0:  # front node i; its normal stress is also rear node i's
                    theta = theta_f - span_f * nodes[i]
                    for d in range(3):
                        d_theta[d] = d_tf[d] - d_span_f[d] * nodes[i]
                else:
                    theta = theta_r + span_r * nodes[i]
                    for d in range(3):
                        d_theta[d] = d_tr[d] + d_span_r[d] * nodes[i]
                cos_t = math.cos(theta)
                sin_t = math.sin(theta)
                depth = 0.0
                if side == 0 or bulldozing:
                    depth = max(depth_f - r * sin_t * sin_t / max(1.0 + cos_t, 1e-300), 0.0)
                    # depth = r (cos theta - cos theta_f)
                    for d in range(3):
                        d_depth[d] = r * (sin_f * d_tf[d] - sin_t * d_theta[d]) if depth > 0.0 else 0.0
                if side == 0:
                    if n == 1.0:
                        sigma = modulus * depth
                        for d in range(3):
                            d_sigma[d] = modulus * d_depth[d]
                    else:
                        sigma = modulus * depth**n
                        for d in range(3):
                            d_sigma[d] = n * sigma / depth * d_depth[d] if depth > 0.0 else 0.0
                    strength = c + sigma * tan_phi
                    for d in range(3):
                        d_strength[d] = d_sigma[d] * tan_phi
                    span = span_f
                else:
                    span = span_r
                wgt = span * weights[i]
                jx = r * (theta_f - theta - one_minus_s * (sin_f - sin_t))
                jy = lateral * (theta_f - theta)
                for d in range(3):
                    d_jx[d] = r * (
                        d_tf[d]
                        - d_theta[d]
                        - d_oms[d] * (sin_f - sin_t)
                        - one_minus_s * (d_sin_f[d] - cos_t * d_theta[d])
                    )
                    d_jy[d] = d_lat[d] * (theta_f - theta) + lateral * (d_tf[d] - d_theta[d])
                tau_x = _shear(strength, d_strength, jx, d_jx, kx, d_kx, d_tx)
                tau_y = _shear(strength, d_strength, jy, d_jy, ky, d_ky, d_ty)
                term_x = tau_x * cos_t - sigma * sin_t
                term_z = tau_x * sin_t + sigma * cos_t
                sums[0] += wgt * term_x
                sums[1] += wgt * term_z
                sums[2] += wgt * tau_x
                sums[3] += wgt * tau_y
                if bulldozing:
                    rb = d1 * (c * depth + 0.5 * d2 * rho_g * depth * depth)
                    lever = r - depth * cos_t
                    sums[4] += wgt * rb * lever
                for d in range(3):
                    d_wgt = (d_span_f[d] if side == 0 else d_span_r[d]) * weights[i]
                    dt = d_theta[d]
                    d_term_x = d_tx[d] * cos_t - tau_x * sin_t * dt - d_sigma[d] * sin_t - sigma * cos_t * dt
                    d_term_z = d_tx[d] * sin_t + tau_x * cos_t * dt + d_sigma[d] * cos_t - sigma * sin_t * dt
                    d_sums[0, d] += d_wgt * term_x + wgt * d_term_x
                    d_sums[1, d] += d_wgt * term_z + wgt * d_term_z
                    d_sums[2, d] += d_wgt * tau_x + wgt * d_tx[d]
                    d_sums[3, d] += d_wgt * tau_y + wgt * d_ty[d]
                    if bulldozing:
                        d_rb = d1 * (c + d2 * rho_g * depth) * d_depth[d]
                        d_lever = -d_depth[d] * cos_t + depth * sin_t * dt
                        d_sums[4, d] += d_wgt * rb * lever + wgt * (d_rb * lever + rb * d_lever)

        out[q, 0] = r * b * sums[0]
        out[q, 2] = r * b * sums[1]
        out[q, 3] = r * r * b * sums[2]
        out[q, 1] = 0.0 - (r * b * sums[3] + direction * sums[4])
        for d in range(3):
            d_out[q, 0, d] = r * b * d_sums[0, d]
            d_out[q, 2, d] = r * b * d_sums[1, d]
            d_out[q, 3, d] = r * r * b * d_sums[2, d]
            d_out[q, 1, d] = -(r * b * d_sums[3, d] + d_dir[d] * sums[4] + direction * d_sums[4, d])


def model_parameters(model: IshigamiWheelModel, wheel: Wheel, soil: Soil) -> Array:
    """The terrain kernel's constants vector for ``model`` (its ``PARAMS`` layout)."""
    a_x, b_x, a_y, b_y = model.k_slip_coefficients
    return np.array(
        [
            wheel.radius,
            wheel.width,
            model.gravity,
            model.sinkage_ratio,
            model.theta_m_a0,
            model.theta_m_a1,
            float(soil.pressure_sinkage == "bekker"),
            float(model.k_slip_dependent),
            a_x,
            b_x,
            a_y,
            b_y,
            float(model.bulldozing),
            model.bulldozing_ramp,
            MAX_ABS_SLIP_ANGLE,
        ]
    )


def analytic_derivatives(model: TerrainModel, soil: Soil, wheel: Wheel, n: int) -> Derivatives | None:
    """Forces and exact derivatives of ``model`` for ``n`` samples x 4 wheels, or None if unavailable.

    ``soil`` holds per-sample fields of shape (n, 1) or scalars. None unless ``model`` is an
    :class:`~uqmob_terramechanics.ishigami_model.IshigamiWheelModel` whose forces this module
    reproduces to 1e-12 (relative to the largest force) on test states in these soils.

    Examples
    --------
    >>> from uqmob_terramechanics.registry import load_terrain_model
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> derivatives = analytic_derivatives(
    ...     load_terrain_model("ishigami-wheel", nodes=3), get_soil("lunar-simulant"), PAPER_WHEEL, 1)
    >>> h, s, beta = np.full((1, 4), 1e-3), np.full((1, 4), 0.2), np.full((1, 4), -0.3)
    >>> forces, d = np.empty((1, 4, 4)), np.empty((1, 4, 4, 3))
    >>> derivatives(h, s, beta, forces, d)
    >>> bool(d[0, 0, 2, 0] > 0)  # the normal force grows with sinkage
    True
    """
    if not isinstance(model, IshigamiWheelModel):
        return None
    columns = np.empty((len(SOIL_ROWS), n))
    for row, name in enumerate(SOIL_ROWS):
        columns[row] = np.broadcast_to(np.asarray(getattr(soil, name), dtype=np.float64).reshape(-1), (n,))
    params = model_parameters(model, wheel, soil)
    nodes, weights = (np.ascontiguousarray(a) for a in graded_gauss_legendre(model.nodes))
    sample_of = np.repeat(np.arange(n, dtype=np.int64), 4)

    def derivatives(sinkage: Array, slip_ratio: Array, slip_angle: Array, out: Array, d_out: Array) -> None:
        forces_and_derivatives(
            np.ascontiguousarray(sinkage).reshape(-1),
            np.ascontiguousarray(slip_ratio).reshape(-1),
            np.ascontiguousarray(slip_angle).reshape(-1),
            columns,
            sample_of,
            params,
            nodes,
            weights,
            out.reshape(-1, 4),
            d_out.reshape(-1, 4, 3),
        )

    # The guard: the same force values as the model on driving, braking, sliding and deep states.
    h = np.broadcast_to([[1e-4, 1e-3, 5e-3, 0.02]], (n, 4))
    s = np.broadcast_to([[0.0, 0.35, -0.4, 0.9]], (n, 4))
    beta = np.broadcast_to([[0.0, -0.4, 0.2, -1.2]], (n, 4))
    forces, d = np.empty((n, 4, 4)), np.empty((n, 4, 4, 3))
    derivatives(h, s, beta, forces, d)
    expected = model.forces(WheelState(h, s, beta), soil, wheel).as_array()
    scale = np.abs(expected).max(axis=(1, 2), keepdims=True)
    if not (np.abs(forces - expected) <= 1e-12 * scale).all() or not np.isfinite(d).all():
        return None
    return derivatives
