"""Each wheel's force and torque from the terrain model, and their derivatives, in the wheel frame.

The rover talks to the wheel-soil model only through the plug-in protocol of
:mod:`uqmob_terramechanics.protocol`: ``forces(WheelState(sinkage, slip_ratio, slip_angle), soil,
wheel)``. This module turns the wheel's local velocities into that state (mirroring and low-speed
fade from :mod:`uqmob_numpy_rover.slip`), adds a vertical damper to the soil's normal force, and
differentiates the result for the semi-implicit integrator.

The slow-speed fade and the mirror are described in :mod:`uqmob_numpy_rover.slip`.

Local variables of a wheel, ``q = (vx, vy, vz, rim, h)``: the wheel-centre velocity along the
wheel's heading, to its left and along the terrain normal [m/s], the rim speed ``r w`` [m/s] and the
sinkage [m]. Local outputs ``f = (fx, fy, fz, torque)`` follow the protocol's conventions.

Vertical damping: the soil's normal force is a stiff spring in the sinkage (about 60 kN/m per
wheel at the lunar simulant's 1 mm static sinkage), with nothing to dissipate a bounce. A linear
damper ``-c vz`` acts while the wheel touches the soil, with ``c = 2 zeta sqrt(k m/4)`` from the
normal stiffness ``k`` at the static sinkage and a quarter of the rover's mass ``m``; ``zeta``
(default 0.5) is the damping ratio. The total normal force never pulls (it is clipped at zero).

Derivatives: those of the terrain model with respect to slip ratio, slip angle and sinkage come
either from ``derivatives`` (exact ones, the terrain model's ``force_derivatives``) or by
forward differences, computed in one call of the model on a stacked batch (base state and three
perturbed copies); either way they are chained analytically to ``q``. They may come from a
cheaper instance of the model (``jacobian_model``, e.g. fewer quadrature nodes): the linearisation
only has to be close for the step to be stable, while the forces themselves always come from
``model``.

Stopped wheels: the horizontal force of a wheel whose joint stands still (``stopped``) is
friction-like: it opposes the sliding velocity, has its full size above the creep speed and fades
to zero at rest over ``creep_speed``. Its tangent derivative along the sliding velocity is zero
above the creep speed (the slip ratio sits at -1, the slip angle barely changes), so a linearly
implicit step there is an explicit one, and at the default step it overshoots the 1 mm/s fade by
centimetres per second: a parked rover chattered sideways and slid 15 cm in 3 s down the 10 deg
slope, and a gentle push on flat ground gained energy. :func:`secant_along_sliding` replaces that
derivative by the secant through rest (``J v = f`` along the sliding velocity ``v``; the tangent
across it is kept), whenever the force dissipates. The step then shrinks the sliding speed toward
zero without crossing it, as an implicit step of friction should; the forces, and so the fixed
points of the scheme, are unchanged. A driven wheel's force at rest is its traction, not zero, so
the secant through rest does not apply to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uqmob_numpy_rover.kernels import STEP_ANGLE, STEP_SINKAGE, STEP_SLIP
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED, wheel_slip
from uqmob_terramechanics.protocol import ForceDerivatives, TerrainModel, WheelState
from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ContactResult:
    """Local forces of every wheel and what the outputs report.

    Attributes
    ----------
    forces : ndarray, shape (..., 4)
        ``(fx, fy, fz, torque)`` acting on each wheel [N, N, N, N m].
    jacobian : ndarray, shape (..., 4, 5) or None
        ``d forces / d (vx, vy, vz, rim, h)``.
    slip_ratio, slip_angle : ndarray
        The slip the terrain model saw (slip angle in rad).
    soil_normal_force : ndarray or None
        The terrain model's own ``fz`` (no damper, no clip), for the energy audit.
    """

    forces: Array
    jacobian: Array | None
    slip_ratio: Array
    slip_angle: Array
    soil_normal_force: Array | None = None


class WheelContact:
    """The wheel forces of a batch of wheels in one soil (a batch of soils).

    Parameters
    ----------
    model : TerrainModel
        The wheel-soil model.
    soil : Soil
        Soil parameters, arrays broadcastable to the wheel shape ``(n, 4)`` (e.g. ``(n, 1)``).
    wheel : Wheel
        Wheel radius and width.
    damping : ndarray
        Vertical damping coefficient ``c`` of each wheel [N s/m], broadcastable to ``(n, 4)``.
    creep_speed : float
        Low-speed fade of the horizontal forces [m/s], see :mod:`uqmob_numpy_rover.slip`.
    jacobian_model : TerrainModel, optional
        The instance that linearises the forces (default: ``model``).
    derivatives : callable, optional
        Exact forces and derivatives of the Jacobian model for wheel states of shape (n, 4) (see
        :func:`uqmob_terramechanics.protocol.exact_force_derivatives`); default: forward
        differences.
    stopped : ndarray of bool, optional
        The wheels whose joints are commanded to stand still, broadcastable to ``(n, 4)``; their
        Jacobians get :func:`secant_along_sliding`. Default: none.
    """

    def __init__(
        self,
        model: TerrainModel,
        soil: Soil,
        wheel: Wheel,
        damping: Array | float = 0.0,
        creep_speed: float = DEFAULT_CREEP_SPEED,
        jacobian_model: TerrainModel | None = None,
        derivatives: ForceDerivatives | None = None,
        stopped: npt.ArrayLike = False,
    ) -> None:
        self.model = model
        self.stopped = np.asarray(stopped, dtype=bool)
        self.jacobian_model = jacobian_model
        self.derivatives = derivatives
        self.soil = soil
        self.wheel = wheel
        self.damping = np.asarray(damping, dtype=np.float64)
        self.creep_speed = float(creep_speed)

    def soil_forces(
        self, sinkage: Array, slip_ratio: Array, slip_angle: Array, model: TerrainModel | None = None
    ) -> Array:
        """The terrain model's ``(fx, fy, fz, torque)`` on the last axis (no fade, no damping)."""
        state = WheelState(sinkage=sinkage, slip_ratio=slip_ratio, slip_angle=slip_angle)
        return (model or self.model).forces(state, self.soil, self.wheel).as_array()

    def evaluate(
        self, vx: Array, vy: Array, vz: Array, rim: Array, h: Array, jacobian: bool
    ) -> ContactResult:
        """Forces on each wheel from its local velocities and sinkage (all of shape ``(n, 4)``)."""
        slip = wheel_slip(vx, vy, rim, self.creep_speed)
        # The slip ratio of a wheel that hardly moves lengthwise means nothing (0/0): fade it to 0
        # with the longitudinal force, which also keeps d s / d v bounded by 1/creep_speed.
        s = slip.scale_long * slip.slip_ratio
        ds_dvx = slip.scale_long * slip.ds_dvx + slip.slip_ratio * slip.dscale_long_dvx
        ds_drim = slip.scale_long * slip.ds_drim + slip.slip_ratio * slip.dscale_long_drim
        beta = slip.slip_angle
        if jacobian and self.derivatives is not None:
            d = np.empty((*s.shape, 4, 3))
            self.derivatives(h, s, beta, np.empty((*s.shape, 4)), d)
            d_h, d_s, d_beta = d[..., 0], d[..., 1], d[..., 2]
            raw = self.soil_forces(h, s, beta)
        elif jacobian:
            # Perturb away from the clip at |s| = 1 and |beta| = 90 deg so the difference sees the slope.
            ds = np.where(s > 0.0, -STEP_SLIP, STEP_SLIP)
            db = np.where(beta > 0.0, -STEP_ANGLE, STEP_ANGLE)
            dh = STEP_SINKAGE
            stacked = self.soil_forces(
                np.stack([h, h, h, h + dh]),
                np.stack([s, s + ds, s, s]),
                np.stack([beta, beta, beta + db, beta]),
                self.jacobian_model,
            )
            base = stacked[0]
            d_s = (stacked[1] - base) / ds[..., None]
            d_beta = (stacked[2] - base) / db[..., None]
            d_h = (stacked[3] - base) / dh
            raw = base if self.jacobian_model is None else self.soil_forces(h, s, beta)
        else:
            raw = self.soil_forces(h, s, beta)

        # fx and torque get the longitudinal fade and the mirror, fy the total fade, fz the damper.
        one, zero = np.ones_like(s), np.zeros_like(s)
        factor = np.stack(
            [slip.direction * slip.scale_long, slip.scale, one, slip.direction * slip.scale_long], axis=-1
        )
        in_contact = h > 0.0
        damper = np.where(in_contact, -self.damping * vz, 0.0)
        fz_total = raw[..., 2] + damper
        pulls = fz_total < 0.0
        forces = factor * raw
        forces[..., 2] = np.where(pulls, 0.0, fz_total)

        jac = None
        if jacobian:
            jac = np.zeros((*s.shape, 4, 5))
            d_factor_dvx = np.stack(
                [
                    slip.direction * slip.dscale_long_dvx,
                    slip.dscale_dvx,
                    zero,
                    slip.direction * slip.dscale_long_dvx,
                ],
                axis=-1,
            )
            d_factor_dvy = np.stack([zero, slip.dscale_dvy, zero, zero], axis=-1)
            d_factor_drim = np.stack(
                [
                    slip.direction * slip.dscale_long_drim,
                    slip.dscale_drim,
                    zero,
                    slip.direction * slip.dscale_long_drim,
                ],
                axis=-1,
            )
            d_vx = d_s * ds_dvx[..., None] + d_beta * slip.dbeta_dvx[..., None]
            d_vy = d_beta * slip.dbeta_dvy[..., None]
            d_rim = d_s * ds_drim[..., None]
            jac[..., 0] = factor * d_vx + d_factor_dvx * raw
            jac[..., 1] = factor * d_vy + d_factor_dvy * raw
            jac[..., 3] = factor * d_rim + d_factor_drim * raw
            jac[..., 4] = factor * d_h
            jac[..., 2, 2] = np.where(in_contact, -self.damping, 0.0) * np.ones_like(s)
            jac[..., 2, :] = np.where(pulls[..., None], 0.0, jac[..., 2, :])
            if self.stopped.any():
                secant_along_sliding(jac, forces, vx, vy, np.broadcast_to(self.stopped, s.shape))
        return ContactResult(
            forces=forces, jacobian=jac, slip_ratio=s, slip_angle=beta, soil_normal_force=raw[..., 2]
        )


def secant_along_sliding(
    jacobian: Array, forces: Array, vx: Array, vy: Array, wheels: npt.NDArray[np.bool_]
) -> None:
    """Make ``jacobian`` the secant through rest along each selected wheel's sliding velocity, in place.

    For the wheels in ``wheels`` (bool, shape (...)) that slide (``v = (vx, vy) != 0``) against a
    dissipating horizontal force (``fx vx + fy vy < 0``), the derivatives of ``fx``, ``fy`` and the
    torque along ``v`` become ``f / |v|`` (so that ``J v = f``); across ``v`` they are kept. See the
    module docstring (stopped wheels) for why. The line through rest is exact for a joint that
    stands still on a body that does not turn; a body rotation about the axle gives the rim a
    little speed, and then the force at ``v = 0`` is small but not zero: the secant is still a
    stable linearisation there, only not the exact one.

    Examples
    --------
    A wheel sliding at 5 cm/s against a saturated 6 N, whose tangent along the slide is zero:

    >>> jac = np.zeros((1, 4, 5))
    >>> forces = np.array([[-6.0, 0.0, 30.0, -0.2]])
    >>> secant_along_sliding(jac, forces, np.array([0.05]), np.array([0.0]), np.array([True]))
    >>> jac[0, :, 0].round(9).tolist()  # d (fx, fy, fz, torque) / d vx, per m/s
    [-120.0, 0.0, 0.0, -4.0]
    """
    v2 = vx * vx + vy * vy
    use = wheels & (v2 > 0.0) & (forces[..., 0] * vx + forces[..., 1] * vy < 0.0)
    if not use.any():
        return
    safe = np.where(use, v2, 1.0)
    for a in (0, 1, 3):
        change = np.where(
            use, (forces[..., a] - (jacobian[..., a, 0] * vx + jacobian[..., a, 1] * vy)) / safe, 0.0
        )
        jacobian[..., a, 0] += change * vx
        jacobian[..., a, 1] += change * vy
