"""What a terrain is to a rover: the ground height, its slope and its normal at any points.

A :class:`Terrain` answers for arrays ``x, y`` of any common shape (a rover asks for samples x
wheels at every step) and returns arrays of that shape (``gradient`` and ``normal`` add a last axis
of size 2 and 3). Coordinates are the world frame of the rover backends
(:mod:`uqmob_numpy_rover.frames`): ``x``, ``y`` horizontal [m], ``z`` up [m].

A user's mistake in a terrain file or a terrain table is a :class:`TerrainError`, a
:class:`uqmob.errors.UserInputError` with one message naming the file or key and what is wrong.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from uqmob.errors import UserInputError

Array = npt.NDArray[np.float64]


class TerrainError(UserInputError):
    """A terrain file or terrain table is not valid."""


@runtime_checkable
class Terrain(Protocol):
    """The ground surface ``z = h(x, y)``, vectorised over any array shape.

    Every method takes ``x`` and ``y`` broadcastable to one shape ``S`` and returns arrays of shape
    ``S`` (``height``, ``inside``), ``S + (2,)`` (``gradient``) or ``S + (3,)`` (``normal``).
    """

    def height(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Ground height ``h(x, y)`` [m]."""
        ...

    def gradient(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """``(dh/dx, dh/dy)`` [1] on the last axis."""
        ...

    def normal(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Unit normal pointing out of the ground, ``(-h_x, -h_y, 1) / |.|``, on the last axis."""
        ...

    def inside(self, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """True where the terrain is defined (a rover outside stops with status ``off map``)."""
        ...


def normal_from_gradient(gradient: Array) -> Array:
    """Unit normals ``(-g_x, -g_y, 1) / sqrt(1 + |g|^2)`` from gradients of shape ``(..., 2)``.

    Examples
    --------
    >>> normal_from_gradient(np.array([0.0, 1.0])).round(4).tolist()
    [-0.0, -0.7071, 0.7071]
    """
    g = np.asarray(gradient, dtype=np.float64)
    scale = 1.0 / np.sqrt(1.0 + g[..., 0] ** 2 + g[..., 1] ** 2)
    return np.stack([-g[..., 0] * scale, -g[..., 1] * scale, scale], axis=-1)
