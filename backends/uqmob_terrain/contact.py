"""The local terrain frame under a wheel, and a point's height above the ground along the normal.

What the rovers need to state a wheel's contact on any terrain: sinkage is measured along the local
normal ``n`` and slip in the tangent plane, whose axes follow the wheel's heading
(:func:`local_frames`). On a plane both reduce exactly to today's :class:`uqmob_numpy_rover.frames.Slope`
(tested): the frame of heading ``+x`` is ``Slope.initial_attitude()`` and :func:`height_above` is
``Slope.height_above``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from uqmob_terrain.protocol import Array, Terrain


def local_frames(normal: npt.ArrayLike, heading: npt.ArrayLike) -> Array:
    """Rotation matrices (columns: forward, left, normal) of the local terrain frames.

    Parameters
    ----------
    normal : array_like, shape (..., 3)
        Unit normals of the ground.
    heading : array_like, shape (..., 2) or (..., 3)
        A horizontal (or any) direction the wheel points to, not along the normal; only its
        horizontal part counts.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``forward`` lies in the tangent plane with the horizontal projection of ``heading``;
        ``left = normal x forward``.

    Examples
    --------
    >>> frame = local_frames(np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0]))  # flat, facing +y
    >>> (frame.round(12) + 0.0).tolist()  # + 0.0 turns -0.0 into 0.0
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    n = np.asarray(normal, dtype=np.float64)
    h = np.asarray(heading, dtype=np.float64)[..., :2]
    n, h = np.broadcast_arrays(n, np.concatenate([h, np.zeros((*h.shape[:-1], 1))], axis=-1))
    # The forward axis is straight above the heading: (h_x, h_y, z) with n . forward = 0.
    z = -(n[..., 0] * h[..., 0] + n[..., 1] * h[..., 1]) / n[..., 2]
    forward = np.stack([h[..., 0], h[..., 1], z], axis=-1)
    forward /= np.linalg.norm(forward, axis=-1, keepdims=True)
    left = np.cross(n, forward)
    return np.stack([forward, left, n], axis=-1)


def height_above(terrain: Terrain, points: npt.ArrayLike) -> Array:
    """Distance of ``points`` (shape ``(..., 3)``) above the ground along the local normal [m].

    ``(z - h(x, y)) n_z`` with ``h`` and ``n`` under the point: exact for a plane; on a curved
    surface the error is of order ``d^2 kappa`` for a point ``d`` above ground of curvature
    ``kappa`` (58 um at most for points 5.5 cm above the shipped crater's wall; tested < 0.2 mm).

    Examples
    --------
    >>> from uqmob_terrain.plane import PlaneTerrain
    >>> round(float(height_above(PlaneTerrain(10.0), np.array([0.0, 1.0, 0.0]))), 4)
    -0.1736
    """
    p = np.asarray(points, dtype=np.float64)
    h = terrain.height(p[..., 0], p[..., 1])
    n_z = terrain.normal(p[..., 0], p[..., 1])[..., 2]
    return np.asarray((p[..., 2] - h) * n_z)
