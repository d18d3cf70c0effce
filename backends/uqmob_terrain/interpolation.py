"""C1 interpolation of a height grid: the height and its gradient at any points, in one pass.

Two interpolants, both exact for planes (and the first for every polynomial of degree <= 3):

``"spline"``
    The interpolating bicubic spline of :class:`scipy.interpolate.RectBivariateSpline` (``kx = ky =
    3``, ``s = 0``; FITPACK's not-a-knot ends). C2, fourth-order accurate. FITPACK itself takes
    any rectilinear grid, but a map read from a file must be uniform in ``x`` and in ``y`` for
    either interpolant (:func:`uqmob_terrain.heightmap.grid_problems`). Three FITPACK calls per
    query (value, d/dx, d/dy).
``"cubic-convolution"``
    Keys' cubic convolution (a = -1/2, Catmull-Rom weights) on a uniform grid, with Keys' boundary
    rows ``f[-1] = 3 f[0] - 3 f[1] + f[2]``, which keep the interpolant exact for quadratics up to
    the edge. C1, third-order accurate; height and gradient come from one gather of the 4 x 4
    neighbours. This is the default: it is several times faster than the spline for the ~10^4
    points a rover batch asks for at each step (see ``benchmarks/bench_terrain.py``).

Bilinear interpolation is deliberately absent: its gradient jumps at every cell edge, so the wheel
normals, and with them the contact forces, would jump too.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.interpolate import RectBivariateSpline

from uqmob.fields.cubic_convolution import keys_pad, keys_weights
from uqmob_terrain.protocol import Array

Method = Literal["cubic-convolution", "spline"]
METHODS: tuple[str, ...] = ("cubic-convolution", "spline")


class GridInterpolant:
    """Height and gradient of a grid ``z[i, j] = h(x[i], y[j])`` at arbitrary points.

    Parameters
    ----------
    x, y : ndarray
        Strictly increasing grid coordinates [m], at least 4 each (uniform for cubic convolution).
    z : ndarray, shape (len(x), len(y))
        Heights [m], finite.
    method : {"cubic-convolution", "spline"}
        See the module docstring.

    Examples
    --------
    >>> x, y = np.linspace(0.0, 3.0, 7), np.linspace(-1.0, 1.0, 5)
    >>> z = 0.5 * x[:, None] - 0.25 * y[None, :] + 1.0  # a plane is reproduced exactly
    >>> h, g = GridInterpolant(x, y, z).evaluate(np.array([1.3]), np.array([0.1]))
    >>> round(float(h[0]), 12), g[0].round(12).tolist()
    (1.625, [0.5, -0.25])
    """

    def __init__(self, x: Array, y: Array, z: Array, method: Method = "cubic-convolution") -> None:
        if method not in METHODS:
            raise ValueError(f"interpolation method {method!r}: must be one of {', '.join(METHODS)}")
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        self.method = method
        z = np.asarray(z, dtype=np.float64)
        if method == "spline":
            self._spline = RectBivariateSpline(self.x, self.y, z, kx=3, ky=3, s=0)
        else:
            self._x0, self._y0 = self.x[0], self.y[0]
            self._hx = (self.x[-1] - self.x[0]) / (len(self.x) - 1)
            self._hy = (self.y[-1] - self.y[0]) / (len(self.y) - 1)
            self._padded = keys_pad(keys_pad(z, 0), 1)

    def evaluate(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[Array, Array]:
        """Heights (shape ``S``) and gradients (``S + (2,)``) at points broadcast to shape ``S``.

        Points outside the grid get the edge cell's polynomial continued (check ``inside`` first).
        """
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        if self.method == "spline":
            xf, yf = xb.ravel(), yb.ravel()
            h = self._spline.ev(xf, yf)
            gx = self._spline.ev(xf, yf, dx=1)
            gy = self._spline.ev(xf, yf, dy=1)
            return h.reshape(xb.shape), np.stack([gx, gy], axis=-1).reshape((*xb.shape, 2))
        u = (xb - self._x0) / self._hx
        v = (yb - self._y0) / self._hy
        nx, ny = len(self.x), len(self.y)
        i = np.clip(np.floor(u), 0, nx - 2).astype(np.intp)
        j = np.clip(np.floor(v), 0, ny - 2).astype(np.intp)
        wx, dwx = keys_weights(u - i)
        wy, dwy = keys_weights(v - j)
        # Row i of the padded grid is grid row i - 1: the four neighbours of cell i are rows i..i+3.
        offsets = np.arange(4)
        block = self._padded[(i[..., None] + offsets)[..., :, None], (j[..., None] + offsets)[..., None, :]]
        wy_block = np.einsum("...ab,...b->...a", block, wy)  # (S, 4): interpolated along y first
        h = np.einsum("...a,...a->...", wx, wy_block)
        gx = np.einsum("...a,...a->...", dwx, wy_block) / self._hx
        gy = np.einsum("...a,...ab,...b->...", wx, block, dwy) / self._hy
        return h, np.stack([gx, gy], axis=-1)
