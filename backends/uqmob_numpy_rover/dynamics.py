"""Equations of motion of the rover, eq. (17) of the paper, for a batch of samples at once.

The rover is one rigid body (chassis plus wheels) with six degrees of freedom; each wheel turns
about its axle at the commanded speed, which an ideal controller holds exactly (the paper's
"angular velocity controlled to maintain 0.3 rad/s"), and its steering angle is held. The joint
torques that do this are internal: they do not appear in the body's equations, which are

    m dv/dt = m g + sum_k F_k
    I dW/dt + W x (I W + h) = sum_k (r_k x F_k - T_k a_k)

in the world frame, with ``v`` the velocity of the centre of mass, ``W`` the angular velocity,
``I = R I_body R^T`` the inertia, ``h = sum_k I_spin w_k a_k`` the spinning wheels' angular momentum
relative to the body, ``F_k`` the soil force on wheel ``k`` acting at its centre ``r_k`` (relative to
the centre of mass), ``T_k`` its resistive torque and ``a_k`` its axle. This is eq. (17) with the
wheel rows eliminated by the velocity constraint (``q_dot`` given, ``q_ddot = 0``).

Arrays: ``(n, ...)`` over samples, ``(n, 4, ...)`` over samples and wheels. The generalised velocity
is ``u = (v, W)``, shape ``(n, 6)``, both in world coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uqmob_numpy_rover.frames import Slope, cross

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RoverState:
    """State of a batch of rovers.

    Attributes
    ----------
    position : ndarray, shape (n, 3)
        Centre of mass, world frame [m].
    rotation : ndarray, shape (n, 3, 3)
        Body-to-world rotation.
    velocity : ndarray, shape (n, 3)
        Velocity of the centre of mass, world frame [m/s].
    angular_velocity : ndarray, shape (n, 3)
        Angular velocity, world frame [rad/s].
    wheel_angle : ndarray, shape (n, 4)
        Wheel rotation angles about their axles [rad].
    """

    position: Array
    rotation: Array
    velocity: Array
    angular_velocity: Array
    wheel_angle: Array

    def select(self, mask: Array, other: RoverState) -> RoverState:
        """This state where ``mask`` (shape (n,)) is true, ``other`` elsewhere."""
        fields = ("position", "rotation", "velocity", "angular_velocity", "wheel_angle")
        return RoverState(
            **{
                f: np.where(
                    mask.reshape((-1,) + (1,) * (getattr(self, f).ndim - 1)),
                    getattr(self, f),
                    getattr(other, f),
                )
                for f in fields
            }
        )


@dataclass(frozen=True, eq=False)
class WheelGeometry:
    """Where each wheel is and how it moves, from the body state (world frame).

    Attributes
    ----------
    offset : (n, 4, 3)
        Wheel centre relative to the centre of mass.
    heading, lateral, normal : (n, 4, 3)
        Wheel frame: heading projected into the terrain plane, ``normal x heading``, terrain normal.
    axle : (n, 4, 3)
        The wheel's axle (body-fixed, steered).
    sinkage : (n, 4)
        Penetration of the wheel below the terrain surface, ``r - (height of centre)`` [m].
    rows : (n, 4, 4, 6)
        ``d (vx, vy, vz, rim) / d u``: local velocities and rim speed are ``rows @ u`` (+ the
        wheel's joint rim speed for ``rim``).
    """

    offset: Array
    heading: Array
    lateral: Array
    normal: Array
    axle: Array
    sinkage: Array
    rows: Array


def wheel_geometry(
    state: RoverState,
    offsets_body: Array,
    steering: Array,
    slope: Slope,
    radius: float,
    normals: Array | None = None,
    ground: Array | None = None,
) -> WheelGeometry:
    """The wheel frames, sinkages and velocity maps of every wheel.

    Parameters
    ----------
    state : RoverState
    offsets_body : ndarray, shape (n, 4, 3)
        Wheel centres relative to the centre of mass, body frame.
    steering : ndarray, shape (4,) or (n, 4)
        Steering angles [rad], positive turning the wheel to the left.
    slope : Slope
        The plane, unless ``normals`` are given.
    radius : float
        Wheel radius [m].
    normals : ndarray, shape (n, 4, 3), optional
        The ground's unit normal under each wheel (default: the plane's normal).
    ground : ndarray, shape (n, 4), optional
        The offsets ``d = n . g`` of the tangent planes under the wheels (``g`` the ground point
        under the wheel; default 0, the plane through the origin): a centre ``c`` is ``c . n - d``
        above the ground.
    """
    rot = state.rotation
    offset = offsets_body @ np.swapaxes(rot, 1, 2)  # row k: R @ offsets_body[k]
    cos_d, sin_d = np.cos(steering), np.sin(steering)
    zeros = np.zeros_like(cos_d)
    forward_body = np.stack([cos_d, sin_d, zeros], axis=-1)  # (4, 3) or (n, 4, 3)
    axle_body = np.stack([-sin_d, cos_d, zeros], axis=-1)
    if forward_body.ndim == 2:
        forward = np.swapaxes(rot @ forward_body.T, 1, 2)
        axle = np.swapaxes(rot @ axle_body.T, 1, 2)
    else:
        forward = np.einsum("nij,nkj->nki", rot, forward_body)
        axle = np.einsum("nij,nkj->nki", rot, axle_body)
    normal = np.broadcast_to(slope.normal if normals is None else normals, forward.shape)
    heading = forward - np.sum(forward * normal, axis=-1, keepdims=True) * normal
    heading = heading / np.linalg.norm(heading, axis=-1, keepdims=True)
    lateral = cross(normal, heading)
    centre = state.position[:, None, :] + offset
    if normals is None:
        sinkage = radius - centre @ slope.normal
    else:
        height = np.sum(centre * normal, axis=-1)
        sinkage = radius - (height if ground is None else height - ground)

    rows = np.zeros((*offset.shape[:2], 4, 6))
    for i, e in enumerate((heading, lateral, normal)):
        rows[..., i, :3] = e
        rows[..., i, 3:] = cross(offset, e)  # e . (W x r) = W . (r x e)
    rows[..., 3, 3:] = radius * axle
    return WheelGeometry(offset, heading, lateral, np.array(normal), axle, sinkage, rows)


def wrench_map(geometry: WheelGeometry) -> Array:
    """``d wrench / d (fx, fy, fz, torque)`` of each wheel, shape (n, 4, 6, 4).

    The wrench (force and moment about the centre of mass, world frame) of wheel ``k`` is
    ``map[:, k] @ f[:, k]``; the soil's moment on the wheel is ``-torque`` about the axle.
    """
    g = geometry
    cols = np.zeros((*g.offset.shape[:2], 6, 4))
    # A force along e at r has the wrench (e, r x e): the velocity rows of the same directions.
    cols[..., :3] = np.swapaxes(g.rows[..., :3, :], -1, -2)
    cols[..., 3:, 3] = -g.axle
    return cols


def mass_matrix(mass: Array, inertia_body: Array, rotation: Array) -> tuple[Array, Array]:
    """The 6x6 mass matrix ``diag(m 1, R I R^T)`` per sample and the world inertia ``R I R^T``."""
    inertia = rotation @ inertia_body @ np.swapaxes(rotation, -1, -2)
    m = np.zeros((mass.shape[0], 6, 6))
    m[:, :3, :3] = mass[:, None, None] * np.eye(3)
    m[:, 3:, 3:] = inertia
    return m, inertia


def body_forces(
    mass: Array, inertia_world: Array, state: RoverState, spin_momentum: Array, gravity: float
) -> Array:
    """Gravity and the gyroscopic moment ``-W x (I W + h)``, shape (n, 6)."""
    w = state.angular_velocity
    out = np.zeros((mass.shape[0], 6))
    out[:, 2] = -mass * gravity
    out[:, 3:] = -cross(w, np.einsum("nij,nj->ni", inertia_world, w) + spin_momentum)
    return out
