"""Static sinkage of single wheels: solve ``F_z(h; s, beta) = W`` for h, vectorised.

The root is bracketed by ``[0, max_sinkage]`` (default: the wheel radius, axle level) and found
with SciPy's vectorised Chandrupatla solver (:func:`scipy.optimize.elementwise.find_root`), which
is guaranteed to stay in the bracket and has a bounded iteration count. The cases it cannot
solve are flagged, never NaN:

- zero load: ``h = 0`` exactly, converged, never buried (also on a soil that carries nothing);
- a positive load the soil cannot carry before the wheel sinks to ``max_sinkage``: ``buried``,
  with ``h = max_sinkage`` and ``converged = False``;
- a negative or non-finite load is a user error (:class:`uqmob.errors.UserInputError`) naming the
  first bad element. The soil's values were checked when the soil was built
  (:class:`~uqmob_terramechanics.soil.Soil`), so no NaN soil reaches the solver.
"""

from __future__ import annotations

import copy
import numbers
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import elementwise

from uqmob.contract import is_real_number
from uqmob.errors import UserInputError
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import Array, TerrainModel, WheelForces, WheelState
from uqmob_terramechanics.soil import NUMERIC_FIELDS, Soil
from uqmob_terramechanics.wheel import Wheel


@dataclass(frozen=True, eq=False)
class SinkageSolution:
    """Result of :func:`sinkage_for_load`; every array has the broadcast shape of the inputs.

    Attributes
    ----------
    sinkage : ndarray
        Sinkage h [m] at which ``F_z = W`` (``max_sinkage`` where ``buried``).
    forces : WheelForces
        All forces and the torque at that sinkage.
    converged : ndarray of bool
        ``|F_z - W| <= rtol W`` was reached.
    buried : ndarray of bool
        The soil cannot carry the load before the wheel sinks to ``max_sinkage``.
    iterations : ndarray of int
        Root-finder iterations used (0 where no solve was needed).
    """

    sinkage: Array
    forces: WheelForces
    converged: npt.NDArray[np.bool_]
    buried: npt.NDArray[np.bool_]
    iterations: npt.NDArray[np.int_]


def sinkage_for_load(
    load: npt.ArrayLike,
    soil: Soil,
    wheel: Wheel,
    slip_ratio: npt.ArrayLike = 0.0,
    slip_angle: npt.ArrayLike = 0.0,
    model: TerrainModel | None = None,
    max_sinkage: float | None = None,
    rtol: float = 1e-9,
    maxiter: int = 100,
) -> SinkageSolution:
    """Sinkage at which the normal force carries ``load``, for each element of the broadcast inputs.

    Parameters
    ----------
    load : array_like
        Vertical load W on the wheel [N], >= 0.
    soil, wheel : Soil, Wheel
        Soil (fields may be arrays) and wheel.
    slip_ratio, slip_angle : array_like
        Slip state held fixed while solving [1], [rad].
    model : TerrainModel, optional
        Default :class:`~uqmob_terramechanics.ishigami_model.IshigamiWheelModel`.
    max_sinkage : float, optional
        Upper end of the bracket [m]; default the wheel radius.
    rtol : float
        Relative tolerance on ``F_z / W - 1``.
    maxiter : int
        Iteration cap of the root finder (the solve always ends).

    Examples
    --------
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> sol = sinkage_for_load([0.0, 33.0, 1e6], get_soil("lunar-simulant"), PAPER_WHEEL)
    >>> (sol.sinkage * 1e3).round(2).tolist(), sol.converged.tolist(), sol.buried.tolist()
    ([0.0, 0.79, 55.0], [True, True, False], [False, False, True])
    """
    model = model if model is not None else IshigamiWheelModel()
    w = _checked_load(load)
    if not (isinstance(maxiter, numbers.Integral) and is_real_number(maxiter) and maxiter >= 1):
        raise UserInputError(f"maxiter = {maxiter!r}: must be an integer >= 1")
    if not (is_real_number(rtol) and 0.0 < float(rtol) < 1.0):
        raise UserInputError(f"rtol = {rtol!r}: must be a number in (0, 1)")
    h_max = float(wheel.radius if max_sinkage is None else max_sinkage)
    if not (np.isfinite(h_max) and h_max > 0.0):
        raise UserInputError(f"max_sinkage = {max_sinkage!r} m: must be a positive finite number")
    fields = {f: np.asarray(getattr(soil, f), dtype=np.float64) for f in NUMERIC_FIELDS}
    shape = np.broadcast_shapes(
        w.shape, np.shape(slip_ratio), np.shape(slip_angle), *(a.shape for a in fields.values())
    )
    w, s, beta = (
        np.broadcast_to(np.asarray(a, dtype=np.float64), shape).ravel()
        for a in (load, slip_ratio, slip_angle)
    )
    flat = {f: np.broadcast_to(a, shape).ravel() for f, a in fields.items()}
    flat_soil = _reshaped(soil, flat)

    capacity = model.forces(WheelState(np.full(w.shape, h_max), s, beta), flat_soil, wheel).fz
    # A soil may carry nothing, or even pull (a slightly negative F_z from shear alone): zero
    # load is still solved by h = 0, so only a positive load can bury the wheel.
    buried = (capacity < w) & (w > 0.0)
    active = (w > 0.0) & ~buried
    h = np.where(buried, h_max, 0.0)
    iterations = np.zeros(w.shape, dtype=int)
    if np.any(active):
        names = list(flat)

        def residual(x: Array, load: Array, s: Array, beta: Array, *soil_values: Array) -> Array:
            one = _reshaped(soil, dict(zip(names, soil_values, strict=True)))
            return model.forces(WheelState(x, s, beta), one, wheel).fz / load - 1.0

        args = (w[active], s[active], beta[active], *(flat[f][active] for f in names))
        result = elementwise.find_root(
            residual,
            (0.0, h_max),
            args=args,
            tolerances={"xatol": 0.0, "xrtol": 4.0 * np.finfo(float).eps, "fatol": rtol, "frtol": 0.0},
            maxiter=maxiter,
        )
        h[active] = result.x
        iterations[active] = result.nit
    forces = model.forces(WheelState(h, s, beta), flat_soil, wheel)
    converged = ~buried & (np.abs(forces.fz - w) <= rtol * w)
    return SinkageSolution(
        sinkage=h.reshape(shape),
        forces=WheelForces(*(np.reshape(a, shape) for a in (forces.fx, forces.fy, forces.fz, forces.torque))),
        converged=converged.reshape(shape),
        buried=buried.reshape(shape),
        iterations=iterations.reshape(shape),
    )


def _reshaped(soil: Soil, values: dict[str, Array]) -> Soil:
    """``soil`` with numeric fields replaced by broadcasts or subsets of its own values.

    Those values were range-checked when ``soil`` was built, so this skips the check that
    :meth:`Soil.replace` would repeat on every root-finder iteration.
    """
    new = copy.copy(soil)
    for name, value in values.items():
        object.__setattr__(new, name, value)
    return new


def _checked_load(load: npt.ArrayLike) -> Array:
    """The loads as a float array; a non-number, NaN, inf or negative load names the first one."""
    try:
        w = np.asarray(load, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise UserInputError(f"wheel load must be numbers [N], got {type(load).__name__}") from exc
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(w) & (w >= 0.0))
    if bad.any():
        first = np.flatnonzero(bad)[0]
        where = (
            ""
            if w.ndim == 0
            else "[" + ", ".join(str(int(i)) for i in np.unravel_index(first, w.shape)) + "]"
        )
        raise UserInputError(
            f"wheel load{where} = {w.flat[first].item()!r} N: must be finite and >= 0 "
            f"({int(bad.sum())} of {w.size} loads)"
        )
    return w
