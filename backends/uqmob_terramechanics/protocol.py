"""The terrain-model plug-in point: arrays of wheel states in, arrays of forces and torques out.

Rover backends depend on :class:`TerrainModel`, not on a concrete wheel-soil model. A terrain model
is any object with a ``forces(state, soil, wheel)`` method; it is registered under the entry-point
group ``uqmob.terrain_models`` (see :mod:`uqmob_terramechanics.registry`).

Frame and sign conventions (wheel frame: x forward along the wheel heading, y left, z up along the
terrain normal). Forces are those the soil exerts *on* the wheel:

- ``fx``: drawbar pull, positive forward (traction minus motion resistance);
- ``fy``: side force, positive to the left; it resists lateral slip, so a wheel sliding toward -y
  (``slip_angle < 0``) gets ``fy > 0``;
- ``fz``: normal force, positive up;
- ``torque``: resistive torque about the axle, positive when it opposes forward wheel rotation.

Zero (or negative) sinkage means no contact: all four outputs are exactly zero, never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False, init=False)
class WheelState:
    """Kinematic state of a batch of wheels; the three arrays broadcast to one shape.

    Parameters
    ----------
    sinkage : array_like
        Depth h of the lowest wheel point below the undisturbed terrain surface [m].
    slip_ratio : array_like
        Longitudinal slip ratio s of eq. (18) [1], in [-1, 1].
    slip_angle : array_like
        Slip angle beta of eq. (19) [rad]; its sign is the sign of the lateral velocity.

    Examples
    --------
    >>> WheelState(0.001, [0.0, 0.5], 0.0).shape
    (2,)
    """

    sinkage: Array
    slip_ratio: Array
    slip_angle: Array

    def __init__(self, sinkage: npt.ArrayLike, slip_ratio: npt.ArrayLike, slip_angle: npt.ArrayLike) -> None:
        # Array-likes in, float arrays stored: the attributes are always ndarrays.
        object.__setattr__(self, "sinkage", np.asarray(sinkage, dtype=np.float64))
        object.__setattr__(self, "slip_ratio", np.asarray(slip_ratio, dtype=np.float64))
        object.__setattr__(self, "slip_angle", np.asarray(slip_angle, dtype=np.float64))

    @property
    def shape(self) -> tuple[int, ...]:
        """The common broadcast shape of the state arrays."""
        return np.broadcast_shapes(self.sinkage.shape, self.slip_ratio.shape, self.slip_angle.shape)


@dataclass(frozen=True, eq=False)
class WheelForces:
    """Forces and torque the soil exerts on a batch of wheels, in the wheel frame; one common shape.

    Attributes
    ----------
    fx : ndarray
        Drawbar pull [N], positive forward.
    fy : ndarray
        Side force [N], positive to the left (wheel frame y).
    fz : ndarray
        Normal force [N], positive up.
    torque : ndarray
        Resistive axle torque [N m], positive when opposing forward rotation.
    """

    fx: Array
    fy: Array
    fz: Array
    torque: Array

    @property
    def shape(self) -> tuple[int, ...]:
        """The common shape of the four arrays."""
        return tuple(np.shape(self.fx))

    def as_array(self) -> Array:
        """The four outputs stacked on a new last axis, in the order fx, fy, fz, torque."""
        return np.stack([self.fx, self.fy, self.fz, self.torque], axis=-1)


@runtime_checkable
class TerrainModel(Protocol):
    """What a rover needs from a wheel-soil model.

    Implementations must be picklable (plain attributes), vectorised over any leading shape, and
    return finite values for every finite state, with exactly zero forces at zero sinkage.
    """

    def forces(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        """Forces and torque on each wheel of ``state`` in ``soil``."""
        ...
