"""Two simple wheel-soil models, written against the public plug-in protocol only.

``SimpleTraction`` is the model of issue 14: a normal force from a Reece-type pressure over a patch
of length ``sqrt(2 r h) * 2/3``, drawbar pull ``F_z tan(phi) sign(s) (1 - exp(-|s|/0.1)) - 0.05 F_z``,
side force ``-beta F_z`` and torque ``r * traction``. It only dissipates, but its traction rises
from zero to full in a slip of about 0.1: a stiff force the default steps were not tuned for.

``InjectingTraction`` turns the traction (and the side force) around, into the direction of slip:
a wheel that slips gets pushed the way it slides, so the soil does work on it.
"""

from __future__ import annotations

import numpy as np

from uqmob_terramechanics.contact import pressure_modulus
from uqmob_terramechanics.protocol import WheelForces, WheelState
from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel

#: The slip over which the traction builds up.
SLIP_SCALE = 0.1
#: Motion resistance as a fraction of the normal force.
ROLLING_RESISTANCE = 0.05


def _normal_force(state: WheelState, soil: Soil, wheel: Wheel) -> np.ndarray:
    h = np.clip(state.sinkage, 0.0, wheel.radius)
    pressure = pressure_modulus(soil, wheel.width) * h ** np.asarray(soil.sinkage_exponent)
    return pressure * wheel.width * np.sqrt(2.0 * wheel.radius * h) * 2.0 / 3.0


class SimpleTraction:
    """Reece pressure over a short patch, exponential traction, linear side force (dissipative)."""

    name = "test-simple-traction"
    description = "issue 14's simple traction model (a test plugin)"
    direction = 1.0

    def forces(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        fz = _normal_force(state, soil, wheel)
        s, beta = state.slip_ratio, state.slip_angle
        tan_phi = np.tan(np.deg2rad(soil.friction_angle))
        traction = self.direction * fz * tan_phi * np.sign(s) * (1.0 - np.exp(-np.abs(s) / SLIP_SCALE))
        shape = np.broadcast_shapes(np.shape(fz), np.shape(s), np.shape(beta))
        return WheelForces(
            fx=np.broadcast_to(traction - ROLLING_RESISTANCE * fz, shape).copy(),
            fy=np.broadcast_to(-self.direction * beta * fz, shape).copy(),
            fz=np.broadcast_to(fz, shape).copy(),
            torque=np.broadcast_to(wheel.radius * traction, shape).copy(),
        )


class InjectingTraction(SimpleTraction):
    """:class:`SimpleTraction` with traction and side force in the direction of slip (does work)."""

    name = "test-injecting"
    description = "traction in the direction of slip: a model that injects energy (a test plugin)"
    direction = -1.0
