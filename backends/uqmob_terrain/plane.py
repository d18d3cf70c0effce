"""The planar slope the rover backends drive on today, as a :class:`~uqmob_terrain.protocol.Terrain`.

The plane passes through the world origin and rises at ``slope_deg`` toward the horizontal
direction ``uphill = (sin heading, cos heading, 0)`` (the convention of
:class:`uqmob_numpy_rover.frames.Slope`: ``heading_deg`` turns the rover's initial heading, world
``+x``, from the contour line toward uphill). Its normal is ``cos(slope) z - sin(slope) uphill``,
computed by the same expression as ``Slope.normal``, so both agree to the last bit; its height is
``h = tan(slope) (x sin heading + y cos heading)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uqmob_terrain.protocol import Array


@dataclass(frozen=True)
class PlaneTerrain:
    """An infinite plane through the origin (flat ground for ``slope_deg = 0``).

    Parameters
    ----------
    slope_deg : float
        Inclination of the plane [deg].
    heading_deg : float
        Turn of the rover's initial heading (world ``+x``) from the contour line toward uphill
        [deg]; uphill is ``(sin heading, cos heading)`` in world coordinates.

    Examples
    --------
    >>> plane = PlaneTerrain(slope_deg=10.0)
    >>> float(plane.height(0.0, 1.0)).__round__(4)  # 1 m toward +y, straight uphill
    0.1763
    >>> plane.normal(np.zeros((2, 4)), np.zeros((2, 4))).shape  # samples x wheels x 3
    (2, 4, 3)
    """

    slope_deg: float = 0.0
    heading_deg: float = 0.0

    @property
    def uphill(self) -> Array:
        """Horizontal unit vector in which the plane rises (world frame)."""
        psi = np.deg2rad(self.heading_deg)
        return np.array([np.sin(psi), np.cos(psi), 0.0])

    @property
    def unit_normal(self) -> Array:
        """The plane's unit normal, pointing out of the ground (same expression as ``Slope.normal``)."""
        alpha = np.deg2rad(self.slope_deg)
        return np.cos(alpha) * np.array([0.0, 0.0, 1.0]) - np.sin(alpha) * self.uphill

    @property
    def _gradient(self) -> Array:
        return np.tan(np.deg2rad(self.slope_deg)) * self.uphill[:2]

    def height(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Ground height [m] at ``(x, y)``."""
        gx, gy = self._gradient
        return np.asarray(gx * np.asarray(x, dtype=np.float64) + gy * np.asarray(y, dtype=np.float64))

    def gradient(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """``(dh/dx, dh/dy)``, the same everywhere, broadcast to the points' shape."""
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        return np.broadcast_to(self._gradient, (*shape, 2)).copy()

    def normal(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """The unit normal, broadcast to the points' shape ``+ (3,)``."""
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        return np.broadcast_to(self.unit_normal, (*shape, 3)).copy()

    def inside(self, x: npt.ArrayLike, y: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Always True: the plane has no edge."""
        return np.ones(np.broadcast_shapes(np.shape(x), np.shape(y)), dtype=bool)
