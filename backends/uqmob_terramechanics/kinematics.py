"""Slip ratio and slip angle from wheel velocities (eqs. 18-19), finite everywhere.

The paper's definitions divide by ``r*w`` (driving) or by ``v_x`` (braking); both vanish when a
rover starts (``w = 0``) or is stuck (``v_x = 0``). The limits used here:

- ``r*w = v_x = 0``: no slip, ``s = 0``;
- ``w = 0`` with ``v_x != 0`` (a locked wheel sliding): braking branch, ``s = -1``;
- ``v_x = 0`` with ``w != 0`` (spinning in place): driving branch, ``s = 1``.

Slip angle: ``beta = atan(v_y / |v_x|)``. For forward travel this is eq. (19); using ``|v_x|``
keeps the sign of beta equal to the sign of the lateral velocity also when reversing, which is
what the side force needs in order to resist the slip. ``v_x = 0`` gives ``+-pi/2`` (pure lateral
sliding) and ``v_x = v_y = 0`` gives 0.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def slip_ratio(wheel_speed_rad_s: npt.ArrayLike, radius: npt.ArrayLike, vx: npt.ArrayLike) -> Array:
    """Longitudinal slip ratio of eq. (18), in [-1, 1].

    Parameters
    ----------
    wheel_speed_rad_s : array_like
        Wheel angular velocity w [rad/s], positive for forward rolling.
    radius : array_like
        Wheel radius r [m].
    vx : array_like
        Longitudinal velocity of the wheel centre in the wheel frame [m/s].

    Examples
    --------
    >>> slip_ratio([0.3, 0.3, 0.0, 0.0], 0.055, [0.0165 * 0.5, 0.0, 0.01, 0.0]).round(6).tolist()
    [0.5, 1.0, -1.0, 0.0]
    """
    rw = np.asarray(wheel_speed_rad_s, dtype=np.float64) * np.asarray(radius, dtype=np.float64)
    vx = np.asarray(vx, dtype=np.float64)
    driving = np.abs(rw) >= np.abs(vx)
    denominator = np.where(driving, rw, vx)
    safe = np.where(denominator == 0.0, 1.0, denominator)
    # Both |rw| and |vx| zero only in the driving branch with rw = 0: the numerator is 0 too.
    s = np.where(denominator == 0.0, 0.0, (rw - vx) / safe)
    return np.clip(s, -1.0, 1.0)


def slip_angle(vx: npt.ArrayLike, vy: npt.ArrayLike) -> Array:
    """Slip angle of eq. (19) [rad], in [-pi/2, pi/2], with the sign of ``vy``.

    Examples
    --------
    >>> slip_angle([1.0, 1.0, 0.0, 0.0, -1.0], [0.0, -1.0, 1.0, 0.0, -1.0]).round(4).tolist()
    [0.0, -0.7854, 1.5708, 0.0, -0.7854]
    """
    vx = np.asarray(vx, dtype=np.float64)
    vy = np.asarray(vy, dtype=np.float64)
    return np.arctan2(vy, np.abs(vx))
