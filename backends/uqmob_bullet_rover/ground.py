"""The ground under the four wheels at every Bullet step: height, normal and whether it is on the map.

``bullet-rover`` asks the scenario's :class:`uqmob_terrain.Terrain` for the height and normal
under each wheel centre at every Bullet step (2 ms): 30,000 questions about four points in a 60 s
traverse. The terrain objects answer in numpy, whose per-call overhead (hundreds of microseconds
for four points) would double a run, so :class:`Ground` keeps the arithmetic the same and the calls
cheap:

- a :class:`~uqmob_terrain.PlaneTerrain` is one constant normal: the plane path of
  :func:`~uqmob_bullet_rover._compiled.wheel_kinematics`, exactly today's planar rover;
- a :class:`~uqmob_terrain.HeightmapTerrain` with cubic convolution (the default interpolation) is
  evaluated by the compiled :func:`~uqmob_bullet_rover._compiled.keys_height_normal` on the same
  padded grid (tested against ``height_and_normal`` at round-off), and ``inside`` is its bounds;
  the whole step's ground (:meth:`Ground.at`) is one compiled call,
  :func:`~uqmob_bullet_rover._compiled.keys_ground`;
- any other terrain (the ``spline`` interpolation, a third party's ``Terrain``) is asked through
  its methods.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uqmob.fields.cubic_convolution import keys_pad
from uqmob_bullet_rover._compiled import keys_ground, keys_height_normal
from uqmob_terrain.heightmap import HeightmapTerrain
from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class WheelGround:
    """The ground under the four wheels at one Bullet step (``numpy-rover``'s ``Ground`` for one rover).

    Attributes
    ----------
    normals : (4, 3)
        Unit normal of the ground under each wheel.
    offsets : (4,)
        ``d_k = n_k . g_k``: wheel ``k``'s tangent plane is ``{p : n_k . p = d_k}``.
    foot_x, foot_y : (4,)
        The contact points [m], where the soil is read and ``inside`` is checked.
    inside : bool
        Whether every contact point lies on the map.
    tilt_normal : (3,)
        The normalised mean of the four normals (the up direction for the tip-over check).
    """

    normals: Array
    offsets: Array
    foot_x: Array
    foot_y: Array
    inside: bool
    tilt_normal: Array


class Ground:
    """A terrain seen from one rover's four wheels, at every Bullet step.

    The same geometry as ``numpy-rover``'s :class:`uqmob_numpy_rover.ground.GroundModel`: each
    wheel touches the ground's tangent plane at its lowest rim point ``c - r n`` (``n`` the normal
    under it at the previous step, straight down at the first), where the soil is read and the map
    is checked.

    Parameters
    ----------
    terrain : Terrain
        The scenario's ground.
    radius : float
        Wheel radius [m].

    Attributes
    ----------
    plane_normal : ndarray, shape (3,), or None
        The constant normal of a plane through the origin (None for any other terrain).

    Examples
    --------
    >>> from uqmob_terrain import HeightmapTerrain
    >>> xs, ys = np.linspace(0.0, 10.0, 41), np.linspace(-5.0, 5.0, 41)
    >>> ground = Ground(HeightmapTerrain(xs, ys, 0.1 * ys[None, :] + 0.0 * xs[:, None]), 0.05)
    >>> h, n = ground.under(np.array([1.0, 2.0]), np.array([0.5, -1.0]))
    >>> h.round(12).tolist(), ground.inside(np.array([1.0, 10.5]), np.zeros(2))
    ([0.05, -0.1], False)
    """

    def __init__(self, terrain: Terrain, radius: float) -> None:
        self.terrain = terrain
        self.radius = float(radius)
        self.plane_normal: Array | None = None
        self._grid: tuple[Array, float, float, float, float, int, int] | None = None
        self._bounds: tuple[float, float, float, float] | None = None
        if isinstance(terrain, PlaneTerrain):
            self.plane_normal = np.ascontiguousarray(terrain.unit_normal, dtype=np.float64)
        elif isinstance(terrain, HeightmapTerrain):
            self._bounds = terrain.bounds
            if terrain.method == "cubic-convolution":
                x, y = terrain.x, terrain.y
                self._grid = (
                    np.ascontiguousarray(keys_pad(keys_pad(terrain.elevation, 0), 1)),
                    float(x[0]),
                    float(y[0]),
                    float((x[-1] - x[0]) / (len(x) - 1)),
                    float((y[-1] - y[0]) / (len(y) - 1)),
                    len(x),
                    len(y),
                )
        self._bounds_array = np.array(self._bounds if self._bounds is not None else (0.0, 0.0, 0.0, 0.0))
        self._no_normals = np.zeros((4, 3))

    def under(self, x: Array, y: Array) -> tuple[Array, Array]:
        """Ground heights ``(k,)`` [m] and unit normals ``(k, 3)`` at the points ``(x, y)`` ``(k,)``."""
        if self._grid is not None:
            padded, x0, y0, hx, hy, nx, ny = self._grid
            heights, normals = keys_height_normal(padded, x0, y0, hx, hy, nx, ny, x, y)
            return heights, normals
        height_and_normal = getattr(self.terrain, "height_and_normal", None)
        if callable(height_and_normal):
            h, n = height_and_normal(x, y)
        else:
            h, n = self.terrain.height(x, y), self.terrain.normal(x, y)
        return np.ascontiguousarray(h, dtype=np.float64), np.ascontiguousarray(n, dtype=np.float64)

    def inside(self, x: Array, y: Array) -> bool:
        """Whether every point ``(x, y)`` lies on the map (``Terrain.inside``; edges included)."""
        if self.plane_normal is not None:
            return True
        if self._bounds is not None:
            x0, x1, y0, y1 = self._bounds
            return bool(x.min() >= x0 and x.max() <= x1 and y.min() >= y0 and y.max() <= y1)
        return bool(np.all(self.terrain.inside(x, y)))

    def at(self, centres: Array, previous_normals: Array | None) -> WheelGround:
        """The ground under wheels centred at ``centres`` (4, 3), touching it along ``previous_normals``."""
        if self._grid is not None and self._bounds is not None:  # one compiled call
            has_previous = previous_normals is not None
            previous = previous_normals if previous_normals is not None else self._no_normals
            normals, offsets, fx, fy, tilt, inside = keys_ground(
                *self._grid, self._bounds_array, centres, previous, has_previous, self.radius
            )
            return WheelGround(normals, offsets, fx, fy, bool(inside), tilt)
        foot = centres.copy()
        if previous_normals is None:
            foot[:, 2] -= self.radius
        else:
            foot -= self.radius * previous_normals
        fx, fy = np.ascontiguousarray(foot[:, 0]), np.ascontiguousarray(foot[:, 1])
        h, normals = self.under(fx, fy)
        offsets = normals[:, 0] * fx + normals[:, 1] * fy + normals[:, 2] * h
        tilt = normals.sum(axis=0)
        tilt /= np.sqrt(tilt @ tilt)
        return WheelGround(normals, offsets, fx, fy, self.inside(fx, fy), tilt)
