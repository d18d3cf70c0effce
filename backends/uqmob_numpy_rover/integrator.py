"""The fixed-step semi-implicit (linearly implicit) Euler scheme for the rover.

Why not explicit: at the paper's rim speed of 16.5 mm/s a velocity change of 1 mm/s moves the slip
ratio by 0.06, so the wheel forces act as velocity dampers of thousands of N s/m on a 13.4 kg rover
(time constants of a few ms), and the soil's normal force is a spring near 100 rad/s. Explicit
schemes need steps of about 1 ms for those; the traverse itself changes over seconds.

The scheme: with ``u = (v, W)``, ``f(x, u)`` all forces and moments and ``M`` the mass matrix,

    M (u1 - u0) = dt [ f(x0, u0) + J (u1 - u0) - dt K u1 ]
    x1 = x0 + dt u1          (orientation: R1 = exp(dt [W1]x) R0)

``J = df/du`` holds the wheel forces' dependence on the wheel velocities (slip ratio, slip angle,
rim speed through the body's rotation, the vertical damper) and ``K = -df/dx`` along ``u`` the
normal force's stiffness in the sinkage. This is backward Euler linearised about the current state
(one Newton iteration of implicit Euler, as in Baraff & Witkin's cloth integrator): stable for the
stiff linear part at any step, first order, and with the same fixed points as the exact dynamics,
so steady driving is reproduced independently of the step. The Jacobians come from
:class:`~uqmob_numpy_rover.wheel_contact.WheelContact` and may be refreshed every few steps only
(``jacobian_interval``); the forces themselves are evaluated every step.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.frames import rotation_from_vector

Array = npt.NDArray[np.float64]


def velocity_increment(
    mass_matrix: Array, force: Array, damping_jacobian: Array, stiffness: Array, velocity: Array, dt: float
) -> Array:
    """``u1 - u0`` of the linearly implicit Euler step, for every sample (shapes (n, 6, 6), (n, 6)).

    Examples
    --------
    A unit mass on a linear spring-damper (k = 1e6, c = 1e3) stays bounded with dt = 0.1, a step
    fifty times its explicit stability limit:

    >>> m, k, c = np.ones((1, 1, 1)), np.full((1, 1, 1), 1e6), np.full((1, 1, 1), -1e3)
    >>> x, u = np.ones((1, 1)), np.zeros((1, 1))
    >>> for _ in range(100):
    ...     f = -k[:, :, 0] * x + c[:, :, 0] * u
    ...     u = u + velocity_increment(m, f, c, k, u, 0.1)
    ...     x = x + 0.1 * u
    >>> bool(abs(x[0, 0]) < 1e-3)
    True
    """
    system = mass_matrix - dt * damping_jacobian + dt * dt * stiffness
    rhs = dt * (force - dt * np.einsum("nij,nj->ni", stiffness, velocity))
    return np.linalg.solve(system, rhs[..., None])[..., 0]


def advance(state: RoverState, velocity_new: Array, wheel_speed: Array, dt: float) -> RoverState:
    """Positions from the new velocities (the symplectic half of the step).

    ``velocity_new`` is ``u1 = (v1, W1)``, shape (n, 6); ``wheel_speed`` the joint speeds (n, 4).
    """
    v1, w1 = velocity_new[:, :3], velocity_new[:, 3:]
    return RoverState(
        position=state.position + dt * v1,
        rotation=rotation_from_vector(dt * w1) @ state.rotation,
        velocity=v1,
        angular_velocity=w1,
        wheel_angle=state.wheel_angle + dt * wheel_speed,
    )
