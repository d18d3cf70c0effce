"""Keys' cubic convolution of a heightmap, compiled: heights and normals at many points in one pass.

The same interpolant as :class:`uqmob_terrain.interpolation.GridInterpolant` with
``method = "cubic-convolution"`` (tested to round-off), without numpy's temporaries: a rover asks
for the ground under samples x wheels at every step, where the numpy version's weights and
einsum cost more than the rover's own step. Used by
:meth:`uqmob_terrain.heightmap.HeightmapTerrain.height_and_normal` and by bullet-rover.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def _keys_weights(t, w, dw):  # type: ignore[no-untyped-def]
    t2, t3 = t * t, t * t * t
    w[0], w[1] = (-t3 + 2 * t2 - t) / 2, (3 * t3 - 5 * t2 + 2) / 2
    w[2], w[3] = (-3 * t3 + 4 * t2 + t) / 2, (t3 - t2) / 2
    dw[0], dw[1] = (-3 * t2 + 4 * t - 1) / 2, (9 * t2 - 10 * t) / 2
    dw[2], dw[3] = (-9 * t2 + 8 * t + 1) / 2, (3 * t2 - 2 * t) / 2


@numba.njit(cache=True)
def keys_height_normal(padded, x0, y0, hx, hy, nx, ny, xs, ys):  # type: ignore[no-untyped-def]
    """Heights (k,) and unit normals (k, 3) at points ``(xs, ys)`` of a Keys-interpolated grid.

    ``padded`` is the ``(nx + 2, ny + 2)`` grid with Keys' boundary rows
    (:func:`uqmob.fields.cubic_convolution.keys_pad` on both axes); ``x0``, ``y0`` the first grid
    coordinates and ``hx``, ``hy`` the cell sizes. Points beyond the grid continue the edge cell's
    polynomial, as ``GridInterpolant.evaluate`` does.
    """
    n = xs.shape[0]
    heights = np.empty(n)
    normals = np.empty((n, 3))
    wx, dwx, wy, dwy = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    along_y = np.empty(4)
    for k in range(n):
        u = (xs[k] - x0) / hx
        v = (ys[k] - y0) / hy
        i = int(min(max(math.floor(u), 0.0), nx - 2.0))
        j = int(min(max(math.floor(v), 0.0), ny - 2.0))
        _keys_weights(u - i, wx, dwx)
        _keys_weights(v - j, wy, dwy)
        gy = 0.0
        for a in range(4):
            s = 0.0
            d = 0.0
            for b in range(4):
                s += padded[i + a, j + b] * wy[b]
                d += padded[i + a, j + b] * dwy[b]
            along_y[a] = s
            gy += wx[a] * d
        h = 0.0
        gx = 0.0
        for a in range(4):
            h += wx[a] * along_y[a]
            gx += dwx[a] * along_y[a]
        gx /= hx
        gy /= hy
        scale = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        heights[k] = h
        normals[k, 0], normals[k, 1], normals[k, 2] = -gx * scale, -gy * scale, scale
    return heights, normals
