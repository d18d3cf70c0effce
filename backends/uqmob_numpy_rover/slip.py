"""Slip of a wheel from its velocities, with the derivatives the semi-implicit integrator needs.

The wheel-soil model (eqs. 18-24) describes a wheel travelling *forward*: its contact patch runs
from the exit angle behind the axle to the entry angle in front. Two things follow for a rover
that can also roll back or stand still:

- **Reversing** is the same physics mirrored front to back. When the wheel's dominant motion
  (its rim speed ``r w`` or its travel speed ``v_x``, whichever is larger) points backward, the
  model is evaluated with ``(v_x, r w)`` negated and the longitudinal force and the torque are
  negated back (``direction = -1``). The lateral force and the sinkage do not change sign.
- **Standing still** leaves the slip undefined and the patch's front-rear asymmetry would push a
  resting rover (the model's motion resistance at ``s = 0``). The longitudinal force and the torque
  are therefore scaled by ``min(1, v_long/creep_speed)``, ``v_long = max(|v_x|, |r w|)`` the wheel's
  longitudinal speed, and the side force by ``min(1, v/creep_speed)``, ``v = hypot(v_long, v_y)``.
  (A wheel sliding purely sideways thus gets no longitudinal push from a front-rear asymmetry
  that only forward travel creates.) Far below any driving speed (the default ``creep_speed`` of
  1 mm/s is 6 % of the paper's rim speed of 16.5 mm/s, which the wheels never fall below), this
  leaves a driving rover untouched and makes a rover at rest exert no horizontal force: a viscous
  limit, dissipative by construction. Its price: a rover parked on a slope with locked wheels
  creeps downhill at a fraction of ``creep_speed``.

All functions take and return arrays of any common shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uqmob_terramechanics.kinematics import slip_angle, slip_ratio

Array = npt.NDArray[np.float64]

DEFAULT_CREEP_SPEED = 1e-3
"""Speed [m/s] below which horizontal wheel forces fade out linearly (see the module docstring)."""


@dataclass(frozen=True, eq=False)
class Slip:
    """Slip of each wheel and its partial derivatives with respect to ``vx``, ``vy`` and ``rim``.

    ``rim`` is the rim speed ``r w`` [m/s] (``w`` the wheel's absolute spin about its axle).
    ``scale`` is the low-speed factor of the side force, ``scale_long`` that of the longitudinal
    force and the torque; ``direction`` is +1 or -1.
    """

    slip_ratio: Array
    slip_angle: Array
    direction: Array
    scale: Array
    ds_dvx: Array
    ds_drim: Array
    dbeta_dvx: Array
    dbeta_dvy: Array
    dscale_dvx: Array
    dscale_dvy: Array
    dscale_drim: Array
    scale_long: Array
    dscale_long_dvx: Array
    dscale_long_drim: Array


def wheel_slip(vx: Array, vy: Array, rim: Array, creep_speed: float = DEFAULT_CREEP_SPEED) -> Slip:
    """Slip ratio, slip angle, travel direction and low-speed scale of wheels, with derivatives.

    Parameters
    ----------
    vx, vy : ndarray
        Wheel-centre velocity along the wheel's heading and to its left, in the terrain plane [m/s].
    rim : ndarray
        Rim speed ``r w`` [m/s], positive for forward rolling.
    creep_speed : float
        Speed [m/s] below which the horizontal forces fade out (0 disables the fade).

    Examples
    --------
    >>> slip = wheel_slip(np.array([0.0099, -0.0099, 0.0]), np.array([-0.003, -0.003, 0.0]),
    ...                   np.array([0.0165, -0.0165, 0.0]))
    >>> slip.slip_ratio.round(3).tolist(), slip.direction.tolist(), slip.scale.tolist()
    ([0.4, 0.4, 0.0], [1.0, -1.0, 1.0], [1.0, 1.0, 0.0])
    >>> np.rad2deg(slip.slip_angle).round(2).tolist()
    [-16.86, -16.86, 0.0]
    """
    vx, vy, rim = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (vx, vy, rim)))
    rim_dominates = np.abs(rim) >= np.abs(vx)
    direction = np.where(np.where(rim_dominates, rim, vx) < 0.0, -1.0, 1.0)
    vx_m, rim_m = direction * vx, direction * rim  # the mirrored, forward-travelling wheel

    s = slip_ratio(rim_m, 1.0, vx_m)
    inside = np.abs(s) < 1.0  # the clip of eq. (18) at +-1 has zero slope
    # Driving: s = 1 - vx/rim; braking: s = rim/vx - 1 (mirrored variables, then chain by direction).
    safe_rim = np.where(rim_m == 0.0, 1.0, rim_m)
    safe_vx = np.where(vx_m == 0.0, 1.0, vx_m)
    ds_dvx_m = np.where(rim_dominates, -1.0 / safe_rim, -rim_m / safe_vx**2)
    ds_drim_m = np.where(rim_dominates, vx_m / safe_rim**2, 1.0 / safe_vx)
    ds_dvx = np.where(inside, direction * ds_dvx_m, 0.0)
    ds_drim = np.where(inside, direction * ds_drim_m, 0.0)

    beta = slip_angle(vx, vy)
    speed2 = vx**2 + vy**2
    safe2 = np.where(speed2 == 0.0, 1.0, speed2)
    dbeta_dvx = np.where(speed2 == 0.0, 0.0, -vy * np.sign(vx) / safe2)
    dbeta_dvy = np.where(speed2 == 0.0, 0.0, np.abs(vx) / safe2)

    longitudinal = np.maximum(np.abs(vx), np.abs(rim))
    speed = np.hypot(longitudinal, vy)
    if creep_speed > 0.0:
        scale = np.minimum(1.0, speed / creep_speed)
        fading = (speed < creep_speed) & (speed > 0.0)
        k = np.where(fading, 1.0 / (creep_speed * np.where(speed > 0.0, speed, 1.0)), 0.0)
        dscale_dvy = k * vy
        dscale_dvx = np.where(rim_dominates, 0.0, k * vx)
        dscale_drim = np.where(rim_dominates, k * rim, 0.0)
        scale_long = np.minimum(1.0, longitudinal / creep_speed)
        slope = np.where(longitudinal < creep_speed, 1.0 / creep_speed, 0.0)
        dscale_long_dvx = np.where(rim_dominates, 0.0, slope * np.sign(vx))
        dscale_long_drim = np.where(rim_dominates, slope * np.sign(rim), 0.0)
    else:
        scale = scale_long = np.ones_like(speed)
        dscale_dvx = dscale_dvy = dscale_drim = np.zeros_like(speed)
        dscale_long_dvx = dscale_long_drim = np.zeros_like(speed)
    return Slip(
        slip_ratio=s,
        slip_angle=beta,
        direction=direction,
        scale=scale,
        ds_dvx=ds_dvx,
        ds_drim=ds_drim,
        dbeta_dvx=dbeta_dvx,
        dbeta_dvy=dbeta_dvy,
        dscale_dvx=dscale_dvx,
        dscale_dvy=dscale_dvy,
        dscale_drim=dscale_drim,
        scale_long=scale_long,
        dscale_long_dvx=dscale_long_dvx,
        dscale_long_drim=dscale_long_drim,
    )
