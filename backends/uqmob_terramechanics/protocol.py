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

A model may also offer exact derivatives of its forces (:class:`DifferentiableTerrainModel`); a
rover asks for them with :func:`exact_force_derivatives` and falls back to finite differences when
the model has none.
"""

from __future__ import annotations

from collections.abc import Callable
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


#: ``f(sinkage, slip_ratio, slip_angle, forces_out, derivatives_out)`` for states of shape
#: (samples, wheels): writes the forces (samples, wheels, 4) in the order fx, fy, fz, torque and
#: their derivatives (samples, wheels, 4, 3) in (sinkage, slip ratio, slip angle).
ForceDerivatives = Callable[[Array, Array, Array, Array, Array], None]


@runtime_checkable
class DifferentiableTerrainModel(TerrainModel, Protocol):
    """A terrain model that also gives the exact derivatives of its forces (optional capability)."""

    def force_derivatives(self, soil: Soil, wheel: Wheel, shape: tuple[int, int]) -> ForceDerivatives | None:
        """An evaluator of forces and derivatives for states of ``shape`` in ``soil``, or None.

        ``soil`` holds scalars or per-sample fields of shape (samples, 1). The evaluator is set up
        once (soils packed, constants computed) and called at every step of a simulation.
        """
        ...


def exact_force_derivatives(
    model: TerrainModel, soil: Soil, wheel: Wheel, shape: tuple[int, int]
) -> ForceDerivatives | None:
    """``model.force_derivatives(soil, wheel, shape)`` if the model offers it, else None.

    Examples
    --------
    >>> from uqmob_terramechanics.registry import load_terrain_model
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> soil = get_soil("toyoura-sand")
    >>> exact_force_derivatives(load_terrain_model("ishigami-wheel"), soil, PAPER_WHEEL, (2, 4)) is None
    False
    >>> exact_force_derivatives(load_terrain_model("bekker-wong"), soil, PAPER_WHEEL, (2, 4)) is None
    True
    """
    if isinstance(model, DifferentiableTerrainModel):
        return model.force_derivatives(soil, wheel, shape)
    return None
