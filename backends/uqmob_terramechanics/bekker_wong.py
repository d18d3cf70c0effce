"""A simpler terrain model in closed form: Bekker's rigid wheel with Wong's tractive effort.

It proves the plug-in point (same ``forces`` signature as the paper's model, registered as
``bekker-wong``) and gives a cheap cross-check. For a wheel of radius r and width b at sinkage z,
with ``p = K z^n`` the soil's pressure-sinkage law (:func:`~uqmob_terramechanics.contact.pressure_modulus`,
Reece or Bekker form) and the small-sinkage contact length ``l = sqrt(2 r z)``:

- normal load: ``F_z = I_n b K sqrt(2 r) z^((2n+1)/2)`` with ``I_n = int_0^1 (1 - u^2)^n du
  = (sqrt(pi)/2) Gamma(n+1)/Gamma(n+3/2)``, the exact small-sinkage value of the load integral.
  Bekker's classic ``(3 - n)/3`` is a truncated expansion of ``I_n``: equal at n = 1, 23 % low at
  n = 1.7 (Toyoura sand), and negative for n > 3, so it is not used;
- compaction resistance: ``R_c = b K z^(n+1) / (n+1)``;
- tractive effort (Janosi-Hanamoto averaged over a shear displacement growing linearly to
  ``|s| l`` along the patch): ``H = sign(s) (b l c + F_z tan phi) G(|s| l / k_x)``, with
  ``G(x) = 1 - (1 - exp(-x))/x``;
- drawbar pull ``F_x = H - R_c``, resistive torque ``T = r H``;
- side force, the same average with ``j_y`` growing to ``l (1 - s) |tan beta|``:
  ``F_y = -sign(beta) (b l c + F_z tan phi) G(l (1 - s) |tan beta| / k_y)``.

No bulldozing, no stress distribution, no theta_m: a first-order model, not a replacement for
:class:`~uqmob_terramechanics.ishigami_model.IshigamiWheelModel`.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import numpy.typing as npt
from scipy.special import gammaln

from uqmob.errors import UserInputError
from uqmob_terramechanics.contact import MAX_ABS_SLIP_ANGLE, pressure_modulus
from uqmob_terramechanics.protocol import Array, WheelForces, WheelState
from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel


def load_coefficient(exponent: npt.ArrayLike) -> Array:
    """``I_n = int_0^1 (1 - u^2)^n du = (sqrt(pi)/2) Gamma(n+1)/Gamma(n+3/2)``.

    Examples
    --------
    >>> load_coefficient([0.0, 1.0]).round(12).tolist()  # 1 and Bekker's (3 - n)/3 = 2/3 at n = 1
    [1.0, 0.666666666667]
    """
    n = np.asarray(exponent, dtype=np.float64)
    return np.asarray(0.5 * np.sqrt(np.pi) * np.exp(gammaln(n + 1.0) - gammaln(n + 1.5)))


def mean_shear_mobilisation(x: Array) -> Array:
    """``G(x) = 1 - (1 - exp(-x))/x``: mean of ``1 - exp(-j/k)`` for j growing linearly to ``x k``.

    Examples
    --------
    >>> mean_shear_mobilisation(np.array([0.0, 1e-12, 1.0])).round(6).tolist()
    [0.0, 0.0, 0.367879]
    """
    x = np.asarray(x, dtype=np.float64)
    small = x < 1e-6
    safe = np.where(small, 1.0, x)
    return np.where(small, 0.5 * x, 1.0 + np.expm1(-safe) / safe)


class BekkerWongWheelModel:
    """Closed-form rigid wheel on soft soil (Bekker load and compaction, Wong tractive effort).

    Parameters
    ----------
    gravity : float
        g [m/s^2] in the Reece form's weight density rho*g.

    Examples
    --------
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> state = WheelState(0.001, 0.3, -0.1)
    >>> f = BekkerWongWheelModel().forces(state, get_soil("lunar-simulant"), PAPER_WHEEL)
    >>> round(float(f.fz), 1), bool(f.fy > 0)
    (33.4, True)
    """

    name = "bekker-wong"
    description = "closed-form Bekker-Wong rigid wheel (no quadrature; a simple second model)"

    def __init__(self, gravity: float = 9.81) -> None:
        if not (
            isinstance(gravity, numbers.Real)
            and not isinstance(gravity, bool)
            and math.isfinite(gravity)
            and gravity >= 0.0
        ):
            raise UserInputError(f"bekker-wong option gravity = {gravity!r}: must be a finite number >= 0")
        self.gravity: float = float(gravity)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(gravity={self.gravity!r})"

    def forces(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        """Forces and resistive torque per the module docstring (protocol conventions)."""
        n = np.asarray(soil.sinkage_exponent, dtype=np.float64)
        r, b = wheel.radius, wheel.width
        z = np.clip(state.sinkage, 0.0, r)
        s = state.slip_ratio
        beta = np.clip(state.slip_angle, -MAX_ABS_SLIP_ANGLE, MAX_ABS_SLIP_ANGLE)
        modulus = pressure_modulus(soil, b, self.gravity)
        fz = load_coefficient(n) * b * modulus * np.sqrt(2.0 * r) * z ** ((2.0 * n + 1.0) / 2.0)
        compaction = b * modulus * z ** (n + 1.0) / (n + 1.0)
        length = np.sqrt(2.0 * r * z)
        tan_phi = np.tan(np.deg2rad(soil.friction_angle))
        strength = b * length * soil.cohesion + fz * tan_phi
        traction = np.sign(s) * strength * mean_shear_mobilisation(np.abs(s) * length / soil.shear_modulus_x)
        lateral_j = length * (1.0 - s) * np.abs(np.tan(beta))
        fy = -np.sign(beta) * strength * mean_shear_mobilisation(lateral_j / soil.shear_modulus_y)
        shape = np.broadcast_shapes(np.shape(fz), np.shape(traction), np.shape(fy))
        return WheelForces(
            fx=np.broadcast_to(traction - compaction, shape).copy(),
            fy=np.broadcast_to(fy + 0.0, shape).copy(),
            fz=np.broadcast_to(fz, shape).copy(),
            torque=np.broadcast_to(r * traction, shape).copy(),
        )
