"""The rover's per-step arithmetic compiled with numba: the ``"numba"`` engine (default).

The same mathematics as the readable numpy path, which stays the reference (``engine="numpy"``):

- :func:`model_states` is :func:`~uqmob_numpy_rover.dynamics.wheel_geometry`, the wheels' local
  velocities, :func:`~uqmob_numpy_rover.slip.wheel_slip` and the start of
  :meth:`~uqmob_numpy_rover.wheel_contact.WheelContact.evaluate`: the terrain model's inputs
  ``(sinkage, slip ratio, slip angle)`` of every wheel, followed by the three finite-difference
  perturbations when the Jacobians are due by finite differences (:func:`finite_differences`);
- :func:`wheel_loads` is the rest of ``WheelContact.evaluate`` (mirror, low-speed fade, vertical
  damper, the terrain model's derivatives, exact ones from
  the terrain model's ``force_derivatives`` or :func:`finite_differences`, chained to the
  wheel velocities) and of
  :meth:`~uqmob_numpy_rover.simulation.RoverSystem.evaluate` (wrench, linearisation, mass matrix,
  gravity and gyroscopic moment);
- :func:`implicit_euler_step` is :func:`~uqmob_numpy_rover.integrator.velocity_increment` (a 6x6
  Gaussian elimination with partial pivoting per sample) and
  :func:`~uqmob_numpy_rover.integrator.advance`, with the failure checks of the run loop.

The terrain model is still called between :func:`model_states` and :func:`wheel_loads` through its
plug-in protocol, so any registered model works with either engine. Each kernel is one fused loop
over samples x wheels writing into preallocated arrays: the numpy path's cost was its
temporaries and per-call overheads on arrays of (500, 4, 4, 6), not its arithmetic. The tests hold
the two engines together at round-off (1e-12).

:func:`contact_inputs` and :func:`contact_forces` are the no-Jacobian halves of
``WheelContact.evaluate`` for a handful of wheels (``bullet-rover`` calls them for its four wheels
at every Bullet step, where numpy's per-call overheads would be the whole cost).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

#: Finite-difference steps in slip ratio [1], slip angle [rad] and sinkage [m].
STEP_SLIP, STEP_ANGLE, STEP_SINKAGE = 1e-6, 1e-6, 1e-8

#: Failure codes of :func:`implicit_euler_step`.
FINE, DIVERGED, TIPPED = 0, 1, 2


@numba.njit(cache=True, inline="always")
def _sign(x):  # type: ignore[no-untyped-def]
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@numba.njit(cache=True, inline="always")
def _slip(vx, vy, rim, creep_speed):  # type: ignore[no-untyped-def]
    """:func:`~uqmob_numpy_rover.slip.wheel_slip` of one wheel, then the longitudinal fade of the slip.

    Returns ``(s, beta, direction, scale, scale_long, ds_dvx, ds_drim, dbeta_dvx, dbeta_dvy,
    dscale_dvx, dscale_dvy, dscale_drim, dscale_long_dvx, dscale_long_drim)`` where ``s`` is the
    faded slip ratio the terrain model sees and ``ds_*`` its derivatives.
    """
    rim_dominates = abs(rim) >= abs(vx)
    direction = -1.0 if (rim if rim_dominates else vx) < 0.0 else 1.0
    vx_m, rim_m = direction * vx, direction * rim
    # kinematics.slip_ratio(rim_m, 1, vx_m)
    denominator = rim_m if abs(rim_m) >= abs(vx_m) else vx_m
    raw_s = 0.0 if denominator == 0.0 else (rim_m - vx_m) / denominator
    raw_s = min(max(raw_s, -1.0), 1.0)
    inside = abs(raw_s) < 1.0
    safe_rim = 1.0 if rim_m == 0.0 else rim_m
    safe_vx = 1.0 if vx_m == 0.0 else vx_m
    if rim_dominates:
        ds_dvx_m = -1.0 / safe_rim
        ds_drim_m = vx_m / (safe_rim * safe_rim)
    else:
        ds_dvx_m = -rim_m / (safe_vx * safe_vx)
        ds_drim_m = 1.0 / safe_vx
    ds_dvx_raw = direction * ds_dvx_m if inside else 0.0
    ds_drim_raw = direction * ds_drim_m if inside else 0.0

    beta = math.atan2(vy, abs(vx))
    speed2 = vx * vx + vy * vy
    if speed2 == 0.0:
        dbeta_dvx = 0.0
        dbeta_dvy = 0.0
    else:
        dbeta_dvx = -vy * _sign(vx) / speed2
        dbeta_dvy = abs(vx) / speed2

    longitudinal = max(abs(vx), abs(rim))
    if creep_speed > 0.0:
        speed = math.hypot(longitudinal, vy)
        scale = min(1.0, speed / creep_speed)
        fading = speed < creep_speed and speed > 0.0
        k = 1.0 / (creep_speed * speed) if fading else 0.0
        dscale_dvy = k * vy
        dscale_dvx = 0.0 if rim_dominates else k * vx
        dscale_drim = k * rim if rim_dominates else 0.0
        scale_long = min(1.0, longitudinal / creep_speed)
        slope = 1.0 / creep_speed if longitudinal < creep_speed else 0.0
        dscale_long_dvx = 0.0 if rim_dominates else slope * _sign(vx)
        dscale_long_drim = slope * _sign(rim) if rim_dominates else 0.0
    else:
        scale = 1.0
        scale_long = 1.0
        dscale_dvx = dscale_dvy = dscale_drim = 0.0
        dscale_long_dvx = dscale_long_drim = 0.0
    # WheelContact.evaluate: fade the slip ratio with the longitudinal force (0/0 at rest).
    s = scale_long * raw_s
    ds_dvx = scale_long * ds_dvx_raw + raw_s * dscale_long_dvx
    ds_drim = scale_long * ds_drim_raw + raw_s * dscale_long_drim
    return (
        s,
        beta,
        direction,
        scale,
        scale_long,
        ds_dvx,
        ds_drim,
        dbeta_dvx,
        dbeta_dvy,
        dscale_dvx,
        dscale_dvy,
        dscale_drim,
        dscale_long_dvx,
        dscale_long_drim,
    )


@numba.njit(cache=True, inline="always")
def _geometry(
    rotation, position, velocity, omega, offset_body, cos_d, sin_d, normal, ground, radius, rows, axle
):  # type: ignore[no-untyped-def]
    """One wheel's velocity rows ``(4, 6)`` and world axle ``(3,)`` (filled in place); returns its sinkage.

    :func:`~uqmob_numpy_rover.dynamics.wheel_geometry` for one sample and wheel: ``normal`` (3,) is
    the ground's unit normal under the wheel and ``ground`` the offset ``d = n . g`` of its tangent
    plane (``g`` the ground point under the wheel; 0 on a plane through the origin), so the wheel
    centre ``c`` is ``c . n - d`` above the ground.
    """
    ob0, ob1, ob2 = offset_body[0], offset_body[1], offset_body[2]
    r0 = rotation[0, 0] * ob0 + rotation[0, 1] * ob1 + rotation[0, 2] * ob2
    r1 = rotation[1, 0] * ob0 + rotation[1, 1] * ob1 + rotation[1, 2] * ob2
    r2 = rotation[2, 0] * ob0 + rotation[2, 1] * ob1 + rotation[2, 2] * ob2
    f0 = rotation[0, 0] * cos_d + rotation[0, 1] * sin_d
    f1 = rotation[1, 0] * cos_d + rotation[1, 1] * sin_d
    f2 = rotation[2, 0] * cos_d + rotation[2, 1] * sin_d
    for i in range(3):
        axle[i] = rotation[i, 0] * (-sin_d) + rotation[i, 1] * cos_d
    along = f0 * normal[0] + f1 * normal[1] + f2 * normal[2]
    h0 = f0 - along * normal[0]
    h1 = f1 - along * normal[1]
    h2 = f2 - along * normal[2]
    norm = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
    h0, h1, h2 = h0 / norm, h1 / norm, h2 / norm
    n0, n1, n2 = normal[0], normal[1], normal[2]
    l0, l1, l2 = n1 * h2 - n2 * h1, n2 * h0 - n0 * h2, n0 * h1 - n1 * h0
    rows[0, 0], rows[0, 1], rows[0, 2] = h0, h1, h2
    rows[1, 0], rows[1, 1], rows[1, 2] = l0, l1, l2
    rows[2, 0], rows[2, 1], rows[2, 2] = n0, n1, n2
    for a in range(3):
        e0, e1, e2 = rows[a, 0], rows[a, 1], rows[a, 2]
        rows[a, 3] = r1 * e2 - r2 * e1  # e . (W x r) = W . (r x e)
        rows[a, 4] = r2 * e0 - r0 * e2
        rows[a, 5] = r0 * e1 - r1 * e0
    rows[3, 0] = rows[3, 1] = rows[3, 2] = 0.0
    for i in range(3):
        rows[3, 3 + i] = radius * axle[i]
    centre = (position[0] + r0) * normal[0] + (position[1] + r1) * normal[1] + (position[2] + r2) * normal[2]
    return radius - (centre - ground)


@numba.njit(cache=True, inline="always")
def _local(rows, velocity, omega, joint_rim, local):  # type: ignore[no-untyped-def]
    """``local = rows @ u`` with ``u = (v, W)``, plus the joint's rim speed on the rim row."""
    for a in range(4):
        local[a] = (
            rows[a, 0] * velocity[0]
            + rows[a, 1] * velocity[1]
            + rows[a, 2] * velocity[2]
            + rows[a, 3] * omega[0]
            + rows[a, 4] * omega[1]
            + rows[a, 5] * omega[2]
        )
    local[3] += joint_rim


@numba.njit(cache=True)
def _model_states_rows(
    lo, hi, position, rotation, velocity, omega, offsets_body, steering, normals, ground, radius, wheel_speed,
    creep_speed, out,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """The terrain model's inputs of every wheel into ``out`` (3, m, n, 4): sinkage, slip ratio, slip angle.

    ``m = 1``: the current state; ``m = 4``: also the forward-difference perturbations in slip ratio,
    slip angle and sinkage (``WheelContact.evaluate``'s stacked batch), for the Jacobians.
    ``steering`` and ``wheel_speed`` are each wheel's commands (n, 4); ``normals`` (n, 4, 3) and
    ``ground`` (n, 4) the ground's tangent plane under each wheel (see :func:`_geometry`).
    """
    m = out.shape[1]
    rows = np.empty((4, 6))
    axle = np.empty(3)
    local = np.empty(4)
    for i in range(lo, hi):
        for k in range(4):
            cos_d, sin_d = math.cos(steering[i, k]), math.sin(steering[i, k])
            h = _geometry(
                rotation[i], position[i], velocity[i], omega[i], offsets_body[i, k], cos_d, sin_d,
                normals[i, k], ground[i, k], radius, rows, axle,
            )  # fmt: skip
            _local(rows, velocity[i], omega[i], radius * wheel_speed[i, k], local)
            slip = _slip(local[0], local[1], local[3], creep_speed)
            s, beta = slip[0], slip[1]
            for j in range(m):
                out[0, j, i, k] = h
                out[1, j, i, k] = s
                out[2, j, i, k] = beta
            if m == 4:
                # Away from the clip at |s| = 1 and |beta| = 90 deg, so the difference sees the slope.
                out[1, 1, i, k] = s + (-STEP_SLIP if s > 0.0 else STEP_SLIP)
                out[2, 2, i, k] = beta + (-STEP_ANGLE if beta > 0.0 else STEP_ANGLE)
                out[0, 3, i, k] = h + STEP_SINKAGE


@numba.njit(cache=True)
def finite_differences(jacobian_raw, states, out):  # type: ignore[no-untyped-def]
    """``d raw / d (h, s, beta)`` (n, 4, 4, 3) from the model at the four states of :func:`model_states`.

    ``jacobian_raw`` (4, n, 4, 4) holds the forces at the base state and its three perturbations,
    ``states`` (3, 4, n, 4) the states themselves.
    """
    n = jacobian_raw.shape[1]
    for i in range(n):
        for k in range(4):
            ds = -STEP_SLIP if states[1, 0, i, k] > 0.0 else STEP_SLIP
            db = -STEP_ANGLE if states[2, 0, i, k] > 0.0 else STEP_ANGLE
            for a in range(4):
                base = jacobian_raw[0, i, k, a]
                out[i, k, a, 0] = (jacobian_raw[3, i, k, a] - base) / STEP_SINKAGE
                out[i, k, a, 1] = (jacobian_raw[1, i, k, a] - base) / ds
                out[i, k, a, 2] = (jacobian_raw[2, i, k, a] - base) / db


@numba.njit(cache=True, inline="always")
def _contact(raw, slip, h, vz, damping, forces):  # type: ignore[no-untyped-def]
    """``WheelContact.evaluate``'s forces of one wheel from the model's raw ones.

    Returns whether the wheel touches the soil and whether the damped normal force would pull.
    """
    direction, scale, scale_long = slip[2], slip[3], slip[4]
    in_contact = h > 0.0
    damper = -damping * vz if in_contact else 0.0
    fz_total = raw[2] + damper
    pulls = fz_total < 0.0
    forces[0] = direction * scale_long * raw[0]
    forces[1] = scale * raw[1]
    forces[2] = 0.0 if pulls else fz_total
    forces[3] = direction * scale_long * raw[3]
    return in_contact, pulls


@numba.njit(cache=True, inline="always")
def _secant_along_sliding(jac, f, vx, vy):  # type: ignore[no-untyped-def]
    """A stopped wheel's horizontal Jacobian, made the secant through rest along its sliding velocity.

    :func:`~uqmob_numpy_rover.wheel_contact.secant_along_sliding` for one wheel: ``jac`` (4, 5)
    over ``(vx, vy, vz, rim, h)``, ``f`` its forces.
    """
    v2 = vx * vx + vy * vy
    if v2 == 0.0 or f[0] * vx + f[1] * vy >= 0.0:
        return
    for a in (0, 1, 3):
        change = (f[a] - (jac[a, 0] * vx + jac[a, 1] * vy)) / v2
        jac[a, 0] += change * vx
        jac[a, 1] += change * vy


@numba.njit(cache=True)
def _wheel_loads_rows(
    lo, hi, position, rotation, velocity, omega, offsets_body, steering, normals, ground, radius, wheel_speed,
    creep_speed, damping, raw, derivatives, mass, inertia_body, spin_inertia, gravity,
    force, mass_matrix, damping_jacobian, stiffness, wheel_forces, slip_ratio, slip_angle, sinkage,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """Forces (n, 6), mass matrices (n, 6, 6) and, if ``derivatives`` has rows, the linearisation.

    Parameters
    ----------
    raw : (n, 4, 4)
        The terrain model's ``(fx, fy, fz, torque)`` at the current state (the force model's).
    derivatives : (n, 4, 4, 3) or (0, 4, 4, 3)
        ``d raw / d (h, s, beta)`` (:func:`finite_differences` or the analytic ones); no rows: keep
        ``damping_jacobian`` and ``stiffness`` as they are (reused from an earlier step).
    damping : (n, 4)
        Vertical damping coefficient of each wheel [N s/m].

    The commands and the ground are those of :func:`_model_states_rows`. The other outputs are the
    per-wheel results (n, 4, 4) and (n, 4) of ``ContactResult``.
    """
    refresh = derivatives.shape[0] > 0
    rows = np.empty((4, 6))
    axle = np.empty(3)
    local = np.empty(4)
    f = np.empty(4)
    jac = np.empty((4, 5))
    cols = np.empty((6, 4))
    chained = np.empty((4, 6))
    d_s = np.empty(4)
    d_beta = np.empty(4)
    d_h = np.empty(4)
    factor = np.empty(4)
    spin = np.empty(3)
    inertia = np.empty((3, 3))
    tmp = np.empty((3, 3))
    d_acc = np.empty((6, 6))
    k_acc = np.empty((6, 6))
    for i in range(lo, hi):
        for j in range(6):
            force[i, j] = 0.0
            for l in range(6):
                d_acc[j, l] = 0.0
                k_acc[j, l] = 0.0
        spin[0] = spin[1] = spin[2] = 0.0
        for k in range(4):
            cos_d, sin_d = math.cos(steering[i, k]), math.sin(steering[i, k])
            h = _geometry(
                rotation[i], position[i], velocity[i], omega[i], offsets_body[i, k], cos_d, sin_d,
                normals[i, k], ground[i, k], radius, rows, axle,
            )  # fmt: skip
            _local(rows, velocity[i], omega[i], radius * wheel_speed[i, k], local)
            slip = _slip(local[0], local[1], local[3], creep_speed)
            in_contact, pulls = _contact(raw[i, k], slip, h, local[2], damping[i, k], f)
            sinkage[i, k] = h
            slip_ratio[i, k] = slip[0]
            slip_angle[i, k] = slip[1]
            for a in range(4):
                wheel_forces[i, k, a] = f[a]
            # d wrench / d f: a force along e at r has the wrench (e, r x e), the velocity row of e.
            for j in range(6):
                for a in range(3):
                    cols[j, a] = rows[a, j]
                cols[j, 3] = 0.0
            for j in range(3):
                cols[3 + j, 3] = -axle[j]
            for j in range(6):
                acc = 0.0
                for a in range(4):
                    acc += cols[j, a] * f[a]
                force[i, j] += acc
            w = spin_inertia[i] * wheel_speed[i, k]
            for j in range(3):
                spin[j] += w * axle[j]
            if not refresh:
                continue

            direction, scale_long = slip[2], slip[4]
            factor[0] = direction * scale_long
            factor[1] = slip[3]
            factor[2] = 1.0
            factor[3] = direction * scale_long
            for a in range(4):
                d_h[a] = derivatives[i, k, a, 0]
                d_s[a] = derivatives[i, k, a, 1]
                d_beta[a] = derivatives[i, k, a, 2]
            ds_dvx, ds_drim, dbeta_dvx, dbeta_dvy = slip[5], slip[6], slip[7], slip[8]
            dscale_dvx, dscale_dvy, dscale_drim = slip[9], slip[10], slip[11]
            dsl_dvx, dsl_drim = slip[12], slip[13]
            r = raw[i, k]
            for a in range(4):
                d_vx = d_s[a] * ds_dvx + d_beta[a] * dbeta_dvx
                d_vy = d_beta[a] * dbeta_dvy
                d_rim = d_s[a] * ds_drim
                if a == 1:
                    jac[a, 0] = factor[a] * d_vx + dscale_dvx * r[a]
                    jac[a, 1] = factor[a] * d_vy + dscale_dvy * r[a]
                    jac[a, 3] = factor[a] * d_rim + dscale_drim * r[a]
                elif a == 2:
                    jac[a, 0] = factor[a] * d_vx + 0.0 * r[a]
                    jac[a, 1] = factor[a] * d_vy + 0.0 * r[a]
                    jac[a, 3] = factor[a] * d_rim + 0.0 * r[a]
                else:
                    jac[a, 0] = factor[a] * d_vx + direction * dsl_dvx * r[a]
                    jac[a, 1] = factor[a] * d_vy + 0.0 * r[a]
                    jac[a, 3] = factor[a] * d_rim + direction * dsl_drim * r[a]
                jac[a, 2] = 0.0
                jac[a, 4] = factor[a] * d_h[a]
            jac[2, 2] = -damping[i, k] if in_contact else 0.0
            if pulls:
                for b in range(5):
                    jac[2, b] = 0.0
            if wheel_speed[i, k] == 0.0:
                _secant_along_sliding(jac, f, local[0], local[1])
            # d f / d u = jac[:, :4] @ rows; the sinkage follows the normal row: d h / d x = -normal.
            for a in range(4):
                for l in range(6):
                    chained[a, l] = (
                        jac[a, 0] * rows[0, l] + jac[a, 1] * rows[1, l] + jac[a, 2] * rows[2, l]
                        + jac[a, 3] * rows[3, l]
                    )  # fmt: skip
            # D += sum_a cols[:, a] (x) chained[a]; K += (sum_a cols[:, a] jac[a, 4]) (x) normal row.
            for j in range(6):
                c0, c1, c2, c3 = cols[j, 0], cols[j, 1], cols[j, 2], cols[j, 3]
                k_col = c0 * jac[0, 4] + c1 * jac[1, 4] + c2 * jac[2, 4] + c3 * jac[3, 4]
                for l in range(6):
                    d_acc[j, l] += (
                        c0 * chained[0, l] + c1 * chained[1, l] + c2 * chained[2, l] + (c3 * chained[3, l])
                    )
                    k_acc[j, l] += k_col * rows[2, l]
        if refresh:
            for j in range(6):
                for l in range(6):
                    damping_jacobian[i, j, l] = d_acc[j, l]
                    stiffness[i, j, l] = k_acc[j, l]

        # Mass matrix diag(m 1, R I R^T); gravity; gyroscopic moment -W x (I W + h).
        rot = rotation[i]
        for a in range(3):
            for b in range(3):
                tmp[a, b] = (
                    rot[a, 0] * inertia_body[i, 0, b]
                    + rot[a, 1] * inertia_body[i, 1, b]
                    + (rot[a, 2] * inertia_body[i, 2, b])
                )
        for a in range(3):
            for b in range(3):
                inertia[a, b] = tmp[a, 0] * rot[b, 0] + tmp[a, 1] * rot[b, 1] + tmp[a, 2] * rot[b, 2]
        for a in range(6):
            for b in range(6):
                mass_matrix[i, a, b] = 0.0
        for a in range(3):
            mass_matrix[i, a, a] = mass[i]
            for b in range(3):
                mass_matrix[i, 3 + a, 3 + b] = inertia[a, b]
        w0, w1, w2 = omega[i, 0], omega[i, 1], omega[i, 2]
        m0 = inertia[0, 0] * w0 + inertia[0, 1] * w1 + inertia[0, 2] * w2 + spin[0]
        m1 = inertia[1, 0] * w0 + inertia[1, 1] * w1 + inertia[1, 2] * w2 + spin[1]
        m2 = inertia[2, 0] * w0 + inertia[2, 1] * w1 + inertia[2, 2] * w2 + spin[2]
        force[i, 2] += -mass[i] * gravity
        force[i, 3] += -(w1 * m2 - w2 * m1)
        force[i, 4] += -(w2 * m0 - w0 * m2)
        force[i, 5] += -(w0 * m1 - w1 * m0)


@numba.njit(cache=True)
def _solve6(a, b, x):  # type: ignore[no-untyped-def]
    """``x = a^-1 b`` for one small system, Gaussian elimination with partial pivoting.

    ``a`` and ``b`` are overwritten.
    """
    size = b.shape[0]
    for c in range(size):
        p = c
        best = abs(a[c, c])
        for r in range(c + 1, size):
            if abs(a[r, c]) > best:
                best = abs(a[r, c])
                p = r
        if p != c:
            for j in range(size):
                a[c, j], a[p, j] = a[p, j], a[c, j]
            b[c], b[p] = b[p], b[c]
        pivot = a[c, c]
        for r in range(c + 1, size):
            factor = a[r, c] / pivot
            if factor != 0.0:
                for j in range(c + 1, size):
                    a[r, j] -= factor * a[c, j]
                b[r] -= factor * b[c]
    for c in range(size - 1, -1, -1):
        acc = b[c]
        for j in range(c + 1, size):
            acc -= a[c, j] * x[j]
        x[c] = acc / a[c, c]


@numba.njit(cache=True)
def _rotation_from_vector(v0, v1, v2, out):  # type: ignore[no-untyped-def]
    """:func:`~uqmob_numpy_rover.frames.rotation_from_vector` of one vector into ``out`` (3, 3)."""
    angle = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if angle < 1e-8:
        a = 1.0 - angle * angle / 6.0
        b = 0.5 - angle * angle / 24.0
    else:
        a = math.sin(angle) / angle
        b = (1.0 - math.cos(angle)) / (angle * angle)
    # k k = v v^T - |v|^2 1 for the cross-product matrix k of v.
    k = ((0.0, -v2, v1), (v2, 0.0, -v0), (-v1, v0, 0.0))
    for i in range(3):
        for j in range(3):
            kk = k[i][0] * k[0][j] + k[i][1] * k[1][j] + k[i][2] * k[2][j]
            out[i, j] = (1.0 if i == j else 0.0) + a * k[i][j] + b * kk


@numba.njit(cache=True)
def _implicit_euler_step_rows(
    lo, hi, position, rotation, velocity, omega, wheel_angle, force, mass_matrix, damping_jacobian, stiffness,
    wheel_speed, dt, alive, normal, max_speed, max_angular_speed, max_tilt_deg, codes,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """One linearly implicit Euler step of every ``alive`` sample, in place; failures in ``codes``.

    A sample whose new state is not finite or too fast (``DIVERGED``) or tilted beyond
    ``max_tilt_deg`` from its terrain normal ``normal[i]`` (``TIPPED``) keeps its old state; dead
    samples stand still. ``wheel_speed`` (n, 4) turns the wheels.
    """
    system = np.empty((6, 6))
    rhs = np.empty(6)
    du = np.empty(6)
    u1 = np.empty(6)
    turn = np.empty((3, 3))
    new_rotation = np.empty((3, 3))
    new_position = np.empty(3)
    for i in range(lo, hi):
        codes[i] = FINE
        if not alive[i]:
            continue
        for a in range(6):
            for b in range(6):
                system[a, b] = (
                    mass_matrix[i, a, b] - dt * damping_jacobian[i, a, b] + dt * dt * stiffness[i, a, b]
                )
        for a in range(6):
            ku = 0.0
            for b in range(6):
                ku += stiffness[i, a, b] * (velocity[i, b] if b < 3 else omega[i, b - 3])
            rhs[a] = dt * (force[i, a] - dt * ku)
        _solve6(system, rhs, du)
        for a in range(6):
            u_a = velocity[i, a] if a < 3 else omega[i, a - 3]
            u1[a] = u_a + du[a]
        _rotation_from_vector(dt * u1[3], dt * u1[4], dt * u1[5], turn)
        finite = True
        for a in range(3):
            for b in range(3):
                new_rotation[a, b] = (
                    turn[a, 0] * rotation[i, 0, b]
                    + turn[a, 1] * rotation[i, 1, b]
                    + (turn[a, 2] * rotation[i, 2, b])
                )
                finite = finite and math.isfinite(new_rotation[a, b])
        for a in range(3):
            new_position[a] = position[i, a] + dt * u1[a]
            finite = finite and math.isfinite(new_position[a])
        for a in range(6):
            finite = finite and math.isfinite(u1[a])
        speed = math.sqrt(u1[0] * u1[0] + u1[1] * u1[1] + u1[2] * u1[2])
        spin = math.sqrt(u1[3] * u1[3] + u1[4] * u1[4] + u1[5] * u1[5])
        if not (finite and speed < max_speed and spin < max_angular_speed):
            codes[i] = DIVERGED
            continue
        up = (
            new_rotation[0, 2] * normal[i, 0]
            + new_rotation[1, 2] * normal[i, 1]
            + new_rotation[2, 2] * normal[i, 2]
        )
        if math.degrees(math.acos(min(1.0, max(-1.0, up)))) > max_tilt_deg:
            codes[i] = TIPPED
            continue
        for a in range(3):
            position[i, a] = new_position[a]
            velocity[i, a] = u1[a]
            omega[i, a] = u1[3 + a]
            for b in range(3):
                rotation[i, a, b] = new_rotation[a, b]
        for k in range(4):
            wheel_angle[i, k] += dt * wheel_speed[i, k]


# -- the per-step kernels: one thread, or the samples split over numba's threads ----------------------
# A batch of PARALLEL_MIN_SAMPLES or more samples runs on the thread pool; a smaller one (a single sample
# at each Bullet step, say) in the calling thread, where waking the pool would cost more than it saves.
PARALLEL_MIN_SAMPLES = 16
# Compile time (numba compiles on first use, ~20 s of a fresh clone's first run): the one-thread kernels
# are plain Python calls of the ``*_rows`` functions, not compiled wrappers, because numba links every
# callee's code into its caller and compiles it again there. The parallel ones name their parameters
# (a ``*args`` tuple through a parfor costs ~0.4 s more to compile) and are compiled only for batches
# that use them. The helpers stay ``inline="always"``: numba does not inline calls between compiled
# functions itself, and without it the wheel loop ran ~2x slower for ~1 s less compiling.


def model_states(*args):  # type: ignore[no-untyped-def]
    """The terrain model's inputs of every wheel, in one thread.

    ``args``: the parameters of :func:`_model_states_rows` after ``lo, hi`` (here all samples).
    """
    _model_states_rows(0, args[0].shape[0], *args)


@numba.njit(parallel=True, cache=True)
def model_states_parallel(
    chunks, position, rotation, velocity, omega, offsets_body, steering, normals, ground, radius, wheel_speed,
    creep_speed, out,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """:func:`model_states` split into ``chunks`` contiguous runs of samples on numba's threads."""
    n = position.shape[0]
    for c in numba.prange(chunks):
        _model_states_rows(
            c * n // chunks, (c + 1) * n // chunks, position, rotation, velocity, omega, offsets_body,
            steering, normals, ground, radius, wheel_speed, creep_speed, out,
        )  # fmt: skip


def wheel_loads(*args):  # type: ignore[no-untyped-def]
    """Forces, mass matrices and linearisation of every sample, in one thread.

    ``args``: the parameters of :func:`_wheel_loads_rows` after ``lo, hi`` (here all samples).
    """
    _wheel_loads_rows(0, args[0].shape[0], *args)


@numba.njit(parallel=True, cache=True)
def wheel_loads_parallel(
    chunks, position, rotation, velocity, omega, offsets_body, steering, normals, ground, radius, wheel_speed,
    creep_speed, damping, raw, derivatives, mass, inertia_body, spin_inertia, gravity,
    force, mass_matrix, damping_jacobian, stiffness, wheel_forces, slip_ratio, slip_angle, sinkage,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """:func:`wheel_loads` split into ``chunks`` contiguous runs of samples on numba's threads."""
    n = position.shape[0]
    for c in numba.prange(chunks):
        _wheel_loads_rows(
            c * n // chunks, (c + 1) * n // chunks, position, rotation, velocity, omega, offsets_body,
            steering, normals, ground, radius, wheel_speed, creep_speed, damping, raw, derivatives, mass,
            inertia_body, spin_inertia, gravity, force, mass_matrix, damping_jacobian, stiffness,
            wheel_forces, slip_ratio, slip_angle, sinkage,
        )  # fmt: skip


def implicit_euler_step(*args):  # type: ignore[no-untyped-def]
    """One implicit Euler step of every sample, in one thread.

    ``args``: the parameters of :func:`_implicit_euler_step_rows` after ``lo, hi`` (here all samples).
    """
    _implicit_euler_step_rows(0, args[0].shape[0], *args)


@numba.njit(parallel=True, cache=True)
def implicit_euler_step_parallel(
    chunks, position, rotation, velocity, omega, wheel_angle, force, mass_matrix, damping_jacobian,
    stiffness, wheel_speed, dt, alive, normal, max_speed, max_angular_speed, max_tilt_deg, codes,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """:func:`implicit_euler_step` split into ``chunks`` contiguous runs of samples on numba's threads."""
    n = position.shape[0]
    for c in numba.prange(chunks):
        _implicit_euler_step_rows(
            c * n // chunks, (c + 1) * n // chunks, position, rotation, velocity, omega, wheel_angle,
            force, mass_matrix, damping_jacobian, stiffness, wheel_speed, dt, alive, normal, max_speed,
            max_angular_speed, max_tilt_deg, codes,
        )  # fmt: skip


# -- the no-Jacobian contact path for a few wheels (bullet-rover) -------------------------------------
@numba.njit(cache=True)
def contact_inputs(local_velocity, rim, creep_speed):  # type: ignore[no-untyped-def]
    """Slip ratio, slip angle [rad], direction (+-1), side-force scale and longitudinal scale of each wheel.

    ``WheelContact.evaluate(jacobian=False)`` up to the terrain-model call: ``local_velocity`` is
    ``(k, 3)`` (``vx, vy, vz`` in the wheel frames), ``rim`` the rim speeds ``r w`` (k,). The slip
    ratio is already faded (what the terrain model must see); finish with :func:`contact_forces`.

    Examples
    --------
    >>> s, beta, direction, scale, scale_long = contact_inputs(
    ...     np.array([[0.0099, -0.003, 0.0], [0.0, 0.0, 0.0]]), np.array([0.0165, 0.0]), 1e-3)
    >>> s.round(3).tolist(), np.rad2deg(beta).round(2).tolist(), scale.tolist()
    ([0.4, 0.0], [-16.86, 0.0], [1.0, 0.0])
    """
    n = local_velocity.shape[0]
    slip_ratio = np.empty(n)
    slip_angle = np.empty(n)
    direction = np.empty(n)
    scale = np.empty(n)
    scale_long = np.empty(n)
    for k in range(n):
        slip = _slip(local_velocity[k, 0], local_velocity[k, 1], rim[k], creep_speed)
        slip_ratio[k] = slip[0]
        slip_angle[k] = slip[1]
        direction[k] = slip[2]
        scale[k] = slip[3]
        scale_long[k] = slip[4]
    return slip_ratio, slip_angle, direction, scale, scale_long


@numba.njit(cache=True)
def contact_forces(raw, direction, scale, scale_long, sinkage, vz, damping):  # type: ignore[no-untyped-def]
    """Each wheel's ``(fx, fy, fz, torque)`` (k, 4) from the terrain model's ``raw`` ones (k, 4).

    The rest of ``WheelContact.evaluate(jacobian=False)``: ``fx`` and the torque get the mirror and
    the longitudinal fade, ``fy`` the total fade, ``fz`` the damper ``-damping vz`` while the wheel
    touches the soil (``sinkage > 0``), clipped so that the soil never pulls.

    Examples
    --------
    >>> raw = np.array([[1.0, 2.0, 30.0, 0.1]])
    >>> contact_forces(raw, np.array([-1.0]), np.array([0.5]), np.array([1.0]), np.array([0.001]),
    ...                np.array([0.01]), 100.0).tolist()
    [[-1.0, 1.0, 29.0, -0.1]]
    """
    n = raw.shape[0]
    forces = np.empty((n, 4))
    slip = np.zeros(5)
    for k in range(n):
        slip[2], slip[3], slip[4] = direction[k], scale[k], scale_long[k]
        _contact(raw[k], slip, sinkage[k], vz[k], damping, forces[k])
    return forces
