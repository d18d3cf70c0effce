"""Keys' cubic convolution on a uniform grid: the weights, their derivatives and the boundary rows.

Keys (1981), a = -1/2 (the Catmull-Rom weights): C1, third-order accurate, exact for quadratics,
including at the edges with Keys' boundary rows ``f[-1] = 3 f[0] - 3 f[1] + f[2]``. Used to
interpolate KL modes from a coarse grid (:mod:`uqmob.fields.kl`) and terrain heights
(``uqmob_terrain.interpolation``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def keys_pad(values: Array, axis: int) -> Array:
    """``values`` with one boundary row added at each end of ``axis``.

    Examples
    --------
    >>> keys_pad(np.array([1.0, 4.0, 9.0, 16.0]), 0).tolist()  # squares: the rows continue them
    [0.0, 1.0, 4.0, 9.0, 16.0, 25.0]
    """
    v = np.moveaxis(np.asarray(values, dtype=np.float64), axis, 0)
    low, high = 3.0 * v[0] - 3.0 * v[1] + v[2], 3.0 * v[-1] - 3.0 * v[-2] + v[-3]
    return np.moveaxis(np.concatenate([low[None], v, high[None]]), 0, axis)


def keys_weights(t: Array) -> tuple[Array, Array]:
    """Weights of the four neighbours ``i-1 .. i+2`` at ``t`` in ``[0, 1]`` and their ``d/dt``.

    Shapes ``t.shape + (4,)``.

    Examples
    --------
    >>> w, dw = keys_weights(np.array([0.0, 0.5]))
    >>> w.tolist(), dw.sum(axis=-1).tolist()  # at a node: that node; the weights always sum to 1
    ([[0.0, 1.0, 0.0, 0.0], [-0.0625, 0.5625, 0.5625, -0.0625]], [0.0, 0.0])
    """
    t2, t3 = t * t, t * t * t
    w = [(-t3 + 2 * t2 - t) / 2, (3 * t3 - 5 * t2 + 2) / 2, (-3 * t3 + 4 * t2 + t) / 2, (t3 - t2) / 2]
    dw = [(-3 * t2 + 4 * t - 1) / 2, (9 * t2 - 10 * t) / 2, (-9 * t2 + 8 * t + 1) / 2, (3 * t2 - 2 * t) / 2]
    return np.stack(w, axis=-1), np.stack(dw, axis=-1)


def keys_stencil(axis: Array, points: Array) -> tuple[npt.NDArray[np.intp], Array]:
    """Indices into the padded axis (shape ``(P, 4)``) and weights at ``points`` clamped to the axis.

    Examples
    --------
    >>> idx, w = keys_stencil(np.linspace(0.0, 3.0, 4), np.array([1.5]))
    >>> idx.tolist(), w.tolist()
    ([[1, 2, 3, 4]], [[-0.0625, 0.5625, 0.5625, -0.0625]])
    """
    step = (axis[-1] - axis[0]) / (axis.size - 1)
    u = (np.clip(points, axis[0], axis[-1]) - axis[0]) / step
    i = np.clip(np.floor(u), 0, axis.size - 2).astype(np.intp)
    return i[:, None] + np.arange(4), keys_weights(u - i)[0]


def keys_matrix(axis: Array, points: Array) -> Array:
    """The dense ``(P, len(axis) + 2)`` matrix of the stencil weights (to interpolate a whole grid)."""
    idx, w = keys_stencil(axis, points)
    matrix = np.zeros((points.size, axis.size + 2))
    np.add.at(matrix, (np.arange(points.size)[:, None], idx), w)
    return matrix
