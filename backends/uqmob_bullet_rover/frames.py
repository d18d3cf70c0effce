"""Frames: world, body and wheel, and the rotations between them (plain numpy, no pybullet).

The world frame and the slope are ``numpy-rover``'s (:class:`uqmob_numpy_rover.frames.Slope`):
z up against gravity, x the horizontal projection of the rover's initial heading, y = z x x; the
terrain is a plane through the origin with unit normal ``Slope.normal``. Bullet simulates in this
world frame directly (gravity along -z), so positions and attitudes need no conversion.

Wheel frame (the terrain model's, see :mod:`uqmob_terramechanics.protocol`): z along the terrain
normal, x the wheel's forward direction projected into the terrain plane, y = z x x (left), built
exactly as ``numpy-rover`` builds it so both backends give the soil the same wheel states.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def wheel_frames(forward: npt.ArrayLike, normal: npt.ArrayLike) -> Array:
    """Wheel frames from each wheel's forward direction and the terrain normal.

    Parameters
    ----------
    forward : array_like, shape (..., 3)
        Each wheel's forward direction (perpendicular to its axle, in the body's x-y plane), world
        coordinates.
    normal : array_like, shape (3,) or (..., 3)
        Unit terrain normal in world coordinates.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rows are the wheel frame's x (heading), y (left) and z (normal) axes in world coordinates,
        so ``frames @ v_world`` is ``v`` in the wheel frame and ``frames.T @ f_wheel`` is ``f`` in
        the world.

    Examples
    --------
    >>> from uqmob_numpy_rover.frames import Slope
    >>> wheel_frames([1.0, 0.0, 0.0], Slope(0.0).normal).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    forward = np.asarray(forward, dtype=np.float64)
    normal = np.broadcast_to(np.asarray(normal, dtype=np.float64), forward.shape)
    heading = forward - np.sum(forward * normal, axis=-1, keepdims=True) * normal
    heading = heading / np.linalg.norm(heading, axis=-1, keepdims=True)
    return np.stack([heading, np.cross(normal, heading), normal], axis=-2)


def to_frame(frames: Array, vectors: npt.ArrayLike) -> Array:
    """World vectors ``(..., 3)`` expressed in ``frames`` (rows = axes), ``(..., 3)`` out.

    Examples
    --------
    >>> f = wheel_frames([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])  # a wheel heading along world +y
    >>> to_frame(f, [0.0, 2.0, 0.0]).round(12).tolist()
    [2.0, 0.0, 0.0]
    """
    return np.asarray(np.einsum("...ij,...j->...i", frames, np.asarray(vectors, dtype=np.float64)))


def to_world(frames: Array, vectors: npt.ArrayLike) -> Array:
    """Vectors given in ``frames`` (rows = axes) expressed in world coordinates: inverse of :func:`to_frame`.

    Examples
    --------
    >>> f = wheel_frames([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    >>> to_world(f, [2.0, 0.0, 0.0]).round(12).tolist()
    [0.0, 2.0, 0.0]
    """
    return np.asarray(np.einsum("...ji,...j->...i", frames, np.asarray(vectors, dtype=np.float64)))
