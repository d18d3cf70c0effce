"""Frames and rotations: the world frame, the planar slope, body attitude and roll-pitch-yaw.

World frame: ``x`` is the horizontal projection of the rover's initial heading, ``z`` points up
(against gravity) and ``y = z cross x`` is horizontal, to the rover's initial left. In the paper's
scenario (heading 0 deg: the rover drives along the contour line with the slope rising to its
left) ``y`` points straight uphill.

The terrain is the plane through the world origin that rises at ``slope_deg`` toward the horizontal
direction ``uphill``; ``heading_deg`` turns the rover's initial heading from the contour line toward
the uphill direction, so ``uphill = (sin heading, cos heading, 0)`` in world coordinates. Its unit
normal is ``n = cos(slope) z - sin(slope) uphill``; a point ``p`` lies ``n . p`` above the surface.

Attitude is a rotation matrix ``R`` (body to world). Roll, pitch and yaw are the z-y-x Euler angles
of ``R`` (``R = Rz(yaw) Ry(pitch) Rx(roll)``): roll > 0 lifts the left side, pitch > 0 lowers the
nose (a positive turn about the left-pointing y axis), yaw > 0 turns the nose to the left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Slope:
    """A planar slope through the world origin (flat ground for ``slope_deg = 0``).

    Examples
    --------
    >>> slope = Slope(slope_deg=10.0, heading_deg=0.0)
    >>> slope.normal.round(4).tolist()
    [0.0, -0.1736, 0.9848]
    >>> round(float(slope.height_above(np.array([0.0, 1.0, 0.0]))), 4)  # 1 m uphill, on the z = 0 level
    -0.1736
    """

    slope_deg: float = 0.0
    heading_deg: float = 0.0

    @property
    def uphill(self) -> Array:
        """Horizontal unit vector in which the terrain rises (world frame)."""
        psi = np.deg2rad(self.heading_deg)
        return np.array([np.sin(psi), np.cos(psi), 0.0])

    @property
    def normal(self) -> Array:
        """Unit normal of the terrain, pointing out of the ground (world frame)."""
        alpha = np.deg2rad(self.slope_deg)
        return np.cos(alpha) * np.array([0.0, 0.0, 1.0]) - np.sin(alpha) * self.uphill

    def height_above(self, points: Array) -> Array:
        """Distance of ``points`` (shape ``(..., 3)``) above the terrain, along its normal [m]."""
        return np.asarray(points @ self.normal)

    def initial_attitude(self) -> Array:
        """Body-to-world rotation of a rover standing on the slope, heading along world ``+x``.

        The body's z axis is the terrain normal and its x axis lies in the terrain plane with a
        horizontal projection along world x.
        """
        z = self.normal
        x = np.array([1.0, 0.0, -z[0] / z[2]])  # in the plane, straight above world x
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(z, x), z])


def skew(v: Array) -> Array:
    """Cross-product matrices ``[v]x`` (``[v]x w = v x w``) for vectors of shape ``(..., 3)``."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def cross(a: Array, b: Array) -> Array:
    """``a x b`` over the last axis (broadcasting); a lean :func:`numpy.cross` for 3-vectors.

    Examples
    --------
    >>> cross(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])).tolist()
    [0.0, 0.0, 1.0]
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def rotation_from_vector(rotvec: Array) -> Array:
    """Rotation matrices ``exp([rotvec]x)`` by Rodrigues' formula; shape ``(..., 3)`` -> ``(..., 3, 3)``.

    Examples
    --------
    >>> rotation_from_vector(np.array([0.0, 0.0, np.pi / 2])).round(12) @ [1.0, 0.0, 0.0]
    array([0., 1., 0.])
    """
    angle = np.linalg.norm(rotvec, axis=-1)
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    # Series expansions keep the coefficients exact near zero rotation.
    a = np.where(small, 1.0 - angle**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = skew(rotvec)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def roll_pitch_yaw(rotation: Array) -> Array:
    """Z-y-x Euler angles (roll, pitch, yaw) [rad] of body-to-world rotations, last axis of size 3.

    Examples
    --------
    >>> R = Slope(10.0).initial_attitude()
    >>> np.rad2deg(roll_pitch_yaw(R)).round(6) + 0.0  # + 0.0 turns -0.0 into 0.0
    array([10.,  0.,  0.])
    """
    r = rotation
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def orthonormalize(rotation: Array) -> Array:
    """The nearest rotation matrices (polar decomposition by SVD), undoing round-off drift."""
    u, _, vt = np.linalg.svd(rotation)
    return np.asarray(u @ vt)
