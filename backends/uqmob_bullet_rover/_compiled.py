"""The per-step arithmetic of one rover's four wheels, compiled with numba.

Bullet steps one rover at 2 ms, so a 60 s traverse is 30,000 steps of four wheels each: on arrays
of four, numpy's per-call overhead (tens of microseconds per ``np.cross`` or ``np.where``) is the
whole cost. These kernels do the same arithmetic as the readable definitions they mirror, in one
call each, and the tests hold them to those definitions at round-off:

- :func:`wheel_kinematics`: :func:`uqmob_bullet_rover.frames.wheel_frames` and the projections of
  :mod:`uqmob_bullet_rover.coupling`;
- :func:`world_loads`: :func:`uqmob_bullet_rover.frames.to_world` of the wheel forces and the
  soil's moments ``-torque * axle`` of :func:`uqmob_bullet_rover.coupling.apply_wheel_loads`;
- :func:`terrain_wheel_kinematics`: :func:`wheel_kinematics` on any terrain, each wheel against
  the tangent plane of the ground under it (``numpy-rover``'s
  :class:`uqmob_numpy_rover.ground.GroundModel`);
- :func:`keys_height_normal`: the height and unit normal of a
  :class:`~uqmob_terrain.HeightmapTerrain` with Keys' cubic convolution
  (``uqmob_terrain.interpolation.GridInterpolant`` and ``normal_from_gradient``).

The wheel-soil forces themselves (slip with the reversing mirror and low-speed fade, the terrain
model, the vertical damper and the no-pull clip) are ``numpy-rover``'s compiled
:func:`uqmob_numpy_rover.kernels.contact_inputs` and :func:`uqmob_numpy_rover.kernels.contact_forces`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from uqmob_terrain.keys_kernel import keys_height_normal  # used below, and by ground.py


@numba.njit(cache=True)
def wheel_kinematics(rotation, centres, velocities, spins, axles_body, normal, radius):  # type: ignore[no-untyped-def]
    """Wheel frames (4, 3, 3), world axles (4, 3), local velocities (4, 3), rim speeds (4,), sinkages (4,).

    ``rotation`` is the body's attitude; ``centres``, ``velocities`` and ``spins`` the wheel links'
    world positions, linear and angular velocities as Bullet reports them; ``axles_body`` the
    steered axles in the body frame.
    """
    n = centres.shape[0]
    frames = np.empty((n, 3, 3))
    axles = np.empty((n, 3))
    local = np.empty((n, 3))
    rim = np.empty(n)
    sinkage = np.empty(n)
    for k in range(n):
        for i in range(3):
            axles[k, i] = (
                rotation[i, 0] * axles_body[k, 0]
                + rotation[i, 1] * axles_body[k, 1]
                + rotation[i, 2] * axles_body[k, 2]
            )
        a0, a1, a2 = axles[k, 0], axles[k, 1], axles[k, 2]
        z0, z1, z2 = rotation[0, 2], rotation[1, 2], rotation[2, 2]
        # forward = axle x body z, then projected into the terrain plane and normalised
        f0, f1, f2 = a1 * z2 - a2 * z1, a2 * z0 - a0 * z2, a0 * z1 - a1 * z0
        along = f0 * normal[0] + f1 * normal[1] + f2 * normal[2]
        h0, h1, h2 = f0 - along * normal[0], f1 - along * normal[1], f2 - along * normal[2]
        norm = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        h0, h1, h2 = h0 / norm, h1 / norm, h2 / norm
        n0, n1, n2 = normal[0], normal[1], normal[2]
        frames[k, 0, 0], frames[k, 0, 1], frames[k, 0, 2] = h0, h1, h2
        frames[k, 1, 0], frames[k, 1, 1], frames[k, 1, 2] = (
            n1 * h2 - n2 * h1,
            n2 * h0 - n0 * h2,
            n0 * h1 - n1 * h0,
        )
        frames[k, 2, 0], frames[k, 2, 1], frames[k, 2, 2] = n0, n1, n2
        for i in range(3):
            local[k, i] = (
                frames[k, i, 0] * velocities[k, 0]
                + frames[k, i, 1] * velocities[k, 1]
                + frames[k, i, 2] * velocities[k, 2]
            )
        rim[k] = radius * (spins[k, 0] * a0 + spins[k, 1] * a1 + spins[k, 2] * a2)
        sinkage[k] = radius - (centres[k, 0] * n0 + centres[k, 1] * n1 + centres[k, 2] * n2)
    return frames, axles, local, rim, sinkage


@numba.njit(cache=True)
def terrain_wheel_kinematics(rotation, centres, velocities, spins, axles_body, normals, offsets, radius):  # type: ignore[no-untyped-def]
    """:func:`wheel_kinematics` against a tangent plane per wheel: ``n_k . p = d_k``.

    ``normals`` (4, 3) are the ground's unit normals under the wheels and ``offsets`` (4,) the
    planes' offsets ``d_k = n_k . g_k`` (``g_k`` the ground point under wheel ``k``), so the
    sinkage is ``r - (n_k . c_k - d_k)`` and the wheel frame's z axis is ``n_k``; on a plane
    through the origin (``d = 0``) this is :func:`wheel_kinematics`.
    """
    n = centres.shape[0]
    frames = np.empty((n, 3, 3))
    axles = np.empty((n, 3))
    local = np.empty((n, 3))
    rim = np.empty(n)
    sinkage = np.empty(n)
    for k in range(n):
        for i in range(3):
            axles[k, i] = (
                rotation[i, 0] * axles_body[k, 0]
                + rotation[i, 1] * axles_body[k, 1]
                + rotation[i, 2] * axles_body[k, 2]
            )
        a0, a1, a2 = axles[k, 0], axles[k, 1], axles[k, 2]
        z0, z1, z2 = rotation[0, 2], rotation[1, 2], rotation[2, 2]
        n0, n1, n2 = normals[k, 0], normals[k, 1], normals[k, 2]
        f0, f1, f2 = a1 * z2 - a2 * z1, a2 * z0 - a0 * z2, a0 * z1 - a1 * z0
        along = f0 * n0 + f1 * n1 + f2 * n2
        h0, h1, h2 = f0 - along * n0, f1 - along * n1, f2 - along * n2
        norm = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        h0, h1, h2 = h0 / norm, h1 / norm, h2 / norm
        frames[k, 0, 0], frames[k, 0, 1], frames[k, 0, 2] = h0, h1, h2
        frames[k, 1, 0], frames[k, 1, 1], frames[k, 1, 2] = (
            n1 * h2 - n2 * h1,
            n2 * h0 - n0 * h2,
            n0 * h1 - n1 * h0,
        )
        frames[k, 2, 0], frames[k, 2, 1], frames[k, 2, 2] = n0, n1, n2
        for i in range(3):
            local[k, i] = (
                frames[k, i, 0] * velocities[k, 0]
                + frames[k, i, 1] * velocities[k, 1]
                + frames[k, i, 2] * velocities[k, 2]
            )
        rim[k] = radius * (spins[k, 0] * a0 + spins[k, 1] * a1 + spins[k, 2] * a2)
        sinkage[k] = radius - (centres[k, 0] * n0 + centres[k, 1] * n1 + centres[k, 2] * n2 - offsets[k])
    return frames, axles, local, rim, sinkage


@numba.njit(cache=True)
def world_loads(forces, frames, axles):  # type: ignore[no-untyped-def]
    """World forces (k, 3) and the soil's moments (k, 3) from wheel-frame ``(fx, fy, fz, torque)`` (k, 4).

    ``frames`` (k, 3, 3) has the wheel frames' axes as rows; the moment on a wheel is ``-torque``
    about its (left-pointing) axle ``axles`` (k, 3).
    """
    n = forces.shape[0]
    world = np.empty((n, 3))
    moments = np.empty((n, 3))
    for k in range(n):
        for i in range(3):
            world[k, i] = (
                forces[k, 0] * frames[k, 0, i]
                + forces[k, 1] * frames[k, 1, i]
                + forces[k, 2] * frames[k, 2, i]
            )
            moments[k, i] = -forces[k, 3] * axles[k, i]
    return world, moments


@numba.njit(cache=True)
def body_state(base_position, base_orientation, base_velocity, base_angular_velocity, body_offset):  # type: ignore[no-untyped-def]
    """Rotation (3, 3), centre-of-mass position (3,) and velocity (3,) from Bullet's base state.

    ``base_orientation`` is Bullet's quaternion ``(x, y, z, w)``; the rover's centre of mass is
    ``body_offset`` (body frame) below the base's: ``p = p_base - R d``, ``v = v_base - w x (R d)``.
    """
    x, y, z, w = base_orientation[0], base_orientation[1], base_orientation[2], base_orientation[3]
    rotation = np.empty((3, 3))
    rotation[0, 0], rotation[0, 1], rotation[0, 2] = (
        1 - 2 * (y * y + z * z),
        2 * (x * y - z * w),
        2 * (x * z + y * w),
    )
    rotation[1, 0], rotation[1, 1], rotation[1, 2] = (
        2 * (x * y + z * w),
        1 - 2 * (x * x + z * z),
        2 * (y * z - x * w),
    )
    rotation[2, 0], rotation[2, 1], rotation[2, 2] = (
        2 * (x * z - y * w),
        2 * (y * z + x * w),
        1 - 2 * (x * x + y * y),
    )
    arm = rotation @ body_offset
    om = base_angular_velocity
    position = np.empty(3)
    velocity = np.empty(3)
    cross = (
        om[1] * arm[2] - om[2] * arm[1],
        om[2] * arm[0] - om[0] * arm[2],
        om[0] * arm[1] - om[1] * arm[0],
    )
    for i in range(3):
        position[i] = base_position[i] - arm[i]
        velocity[i] = base_velocity[i] - cross[i]
    return rotation, position, velocity


#: Codes of :func:`failure_code`, in ``numpy-rover``'s words.
FAILURES = ("", "diverged", "tipped over")


@numba.njit(cache=True)
def failure_code(
    position, rotation, velocity, angular_velocity, normal, max_speed, max_angular_speed, max_tilt_deg
):  # type: ignore[no-untyped-def]
    """0 when the rover is fine, 1 when it diverged (non-finite or too fast), 2 when it tipped over.

    ``numpy-rover``'s rules: speeds beyond ``max_speed`` / ``max_angular_speed`` count as diverged,
    a body z axis more than ``max_tilt_deg`` from the terrain normal as tipped over.
    """
    for v in (position, velocity, angular_velocity):
        for i in range(3):
            if not math.isfinite(v[i]):
                return 1
    for i in range(3):
        for j in range(3):
            if not math.isfinite(rotation[i, j]):
                return 1
    speed = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
    spin = math.sqrt(angular_velocity[0] ** 2 + angular_velocity[1] ** 2 + angular_velocity[2] ** 2)
    if not (speed < max_speed and spin < max_angular_speed):
        return 1
    up = rotation[0, 2] * normal[0] + rotation[1, 2] * normal[1] + rotation[2, 2] * normal[2]
    tilt = math.degrees(math.acos(min(1.0, max(-1.0, up))))
    return 2 if tilt > max_tilt_deg else 0


@numba.njit(cache=True)
def bilinear(values, x, y, px, py):  # type: ignore[no-untyped-def]
    """``values`` (len(x), len(y)) on a uniform grid, interpolated bilinearly at ``(px, py)`` (k,).

    Points beyond the grid take the value at the nearest edge (clamped, as
    ``uqmob.fields.kl``'s separable modes are): the product of two linear interpolations, which is
    how a separable KL expansion's modes vary between nodes.
    """
    nx, ny = x.shape[0], y.shape[0]
    hx, hy = (x[nx - 1] - x[0]) / (nx - 1), (y[ny - 1] - y[0]) / (ny - 1)
    out = np.empty(px.shape[0])
    for k in range(px.shape[0]):
        u = min(max(px[k], x[0]), x[nx - 1])
        v = min(max(py[k], y[0]), y[ny - 1])
        i = int(min(max(math.floor((u - x[0]) / hx), 0.0), nx - 2.0))
        j = int(min(max(math.floor((v - y[0]) / hy), 0.0), ny - 2.0))
        wx = (u - x[i]) / (x[i + 1] - x[i])
        wy = (v - y[j]) / (y[j + 1] - y[j])
        out[k] = (1.0 - wy) * ((1.0 - wx) * values[i, j] + wx * values[i + 1, j]) + wy * (
            (1.0 - wx) * values[i, j + 1] + wx * values[i + 1, j + 1]
        )
    return out


@numba.njit(cache=True)
def hold_locked_wheels(forces, local, stopped, previous, held, dt_over_mass):  # type: ignore[no-untyped-def]
    """The horizontal soil forces on wheels whose joints are told to stand still, made stable (in place).

    A locked wheel sliding slower than the creep speed meets a horizontal force that fades
    linearly with its speed: a damper of about ``F / creep_speed`` (30,000 N s/m per wheel on the
    paper's soils), far stiffer than an explicit 2 ms Bullet step can carry (``c dt / m < 2`` needs
    under 3,000 N s/m), so applied as computed it chatters: the force flips every step and the
    rover slides and turns where it should stand. Each such wheel's force ``(fx, fy)`` (rows of
    ``forces`` (k, 4), wheel frame) is replaced by ``(k F_prev + F) / (1 + k)`` with
    ``k = c dt / m``, ``c = |F| / |v|`` the force's secant damping at the wheel's horizontal
    velocity ``local[:, :2]`` and ``m`` the wheel's share of the rover's mass
    (``dt_over_mass = dt / m``): the linearly implicit Euler step of that damper with the other
    forces on the wheel taken as balancing its previous force. Stable for any ``c``, and equal to
    the soil's force wherever the wheel settles (so a locked rover creeps down a slope at the
    speed the soil allows). ``previous`` (k, 2) and ``held`` (k,) carry each wheel's last force
    between calls; a wheel that starts or stops standing still starts afresh.
    """
    for k in range(forces.shape[0]):
        if not stopped[k]:
            held[k] = False
            continue
        fx, fy = forces[k, 0], forces[k, 1]
        if held[k]:
            speed = math.sqrt(local[k, 0] ** 2 + local[k, 1] ** 2)
            c = math.sqrt(fx * fx + fy * fy) / speed if speed > 0.0 else 0.0
            gain = c * dt_over_mass
            fx = (gain * previous[k, 0] + fx) / (1.0 + gain)
            fy = (gain * previous[k, 1] + fy) / (1.0 + gain)
            forces[k, 0], forces[k, 1] = fx, fy
        previous[k, 0], previous[k, 1] = fx, fy
        held[k] = True


@numba.njit(cache=True)
def keys_ground(padded, x0, y0, hx, hy, nx, ny, bounds, centres, previous, has_previous, radius):  # type: ignore[no-untyped-def]
    """:meth:`uqmob_bullet_rover.ground.Ground.at` on a Keys-interpolated heightmap, in one call.

    The contact points ``c - r n_prev`` (straight down without ``has_previous``), the heights and
    normals there (:func:`keys_height_normal`), the tangent planes' offsets ``n . g``, the
    normalised mean normal and whether every contact point lies within ``bounds`` ``(x0, x1, y0,
    y1)``: normals (k, 3), offsets (k,), foot_x (k,), foot_y (k,), tilt (3,), inside.
    """
    n = centres.shape[0]
    fx = np.empty(n)
    fy = np.empty(n)
    for k in range(n):
        if has_previous:
            fx[k] = centres[k, 0] - radius * previous[k, 0]
            fy[k] = centres[k, 1] - radius * previous[k, 1]
        else:
            fx[k] = centres[k, 0]
            fy[k] = centres[k, 1]
    heights, normals = keys_height_normal(padded, x0, y0, hx, hy, nx, ny, fx, fy)
    offsets = np.empty(n)
    tilt = np.zeros(3)
    inside = True
    for k in range(n):
        offsets[k] = normals[k, 0] * fx[k] + normals[k, 1] * fy[k] + normals[k, 2] * heights[k]
        for i in range(3):
            tilt[i] += normals[k, i]
        if not (bounds[0] <= fx[k] <= bounds[1] and bounds[2] <= fy[k] <= bounds[3]):
            inside = False
    norm = math.sqrt(tilt[0] ** 2 + tilt[1] ** 2 + tilt[2] ** 2)
    for i in range(3):
        tilt[i] /= norm
    return normals, offsets, fx, fy, tilt, inside


@numba.njit(cache=True)
def nearest_rows(rows, x0, hx, nx, y0, hy, ny, px, py, out):  # type: ignore[no-untyped-def]
    """``rows[i, j]`` of the grid node nearest each point (clamped), into ``out`` (k,); True if any changed.

    ``uqmob_terrain.SoilClassMap.rows_at``'s nearest-cell lookup (``rint`` of the position in
    cells, clamped to the grid) for a few points, compared with what ``out`` held.
    """
    changed = False
    for k in range(px.shape[0]):
        i = int(min(max(np.rint((px[k] - x0) / hx), 0.0), nx - 1.0))
        j = int(min(max(np.rint((py[k] - y0) / hy), 0.0), ny - 1.0))
        row = rows[i, j]
        if row != out[k]:
            out[k] = row
            changed = True
    return changed
