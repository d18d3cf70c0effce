"""The paper's four-wheeled rover as one frozen dataclass, shared by the numpy and PyBullet backends.

Section V.A of the paper gives the envelope (0.44 m long, 0.30 m wide, 0.30 m high), the total mass
(13.4 kg) and the wheels (diameter 0.11 m, width 0.06 m). Everything else is ours and documented in
``docs/rover.md``:

- the 13.4 kg are split into a 12.2 kg body and four 0.3 kg wheels;
- the wheel centres sit inside the envelope: wheelbase ``0.44 - 0.11 = 0.33 m`` (the wheels just fit
  the length), track ``0.30 - 0.06 = 0.24 m`` (centre to centre, the wheels just fit the width);
- the centre of mass of the whole rover is 0.10 m above the wheels' lowest points, on the body's
  centre line (so the rover is left-right and front-rear symmetric);
- the body's inertia is that of a solid box of the body's mass and the envelope's dimensions; each
  wheel is a solid cylinder.

Frames: the body frame has its origin at the rover's centre of mass, x forward, y left, z up.
Wheel order everywhere: front_left, front_right, rear_left, rear_right.

Every numeric field may be a float or an array over samples (shape ``(n,)``), which is how uncertain
vehicle parameters reach the batched dynamics; :func:`mass_properties` broadcasts them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uqmob.backend import ParameterInfo
from uqmob.errors import UserInputError, unknown_name_message

FloatOrArray = float | npt.NDArray[np.float64]

WHEEL_NAMES: tuple[str, str, str, str] = ("front_left", "front_right", "rear_left", "rear_right")
"""Wheel order of every per-wheel array and of the ``wheel`` coordinate."""

#: +1 for the front axle, -1 for the rear; +1 for the left side, -1 for the right (WHEEL_NAMES order).
AXLE_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
SIDE_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


@dataclass(frozen=True)
class VehicleField:
    """Name, units and meaning of one numeric vehicle field."""

    name: str
    units: str
    description: str


VEHICLE_FIELDS: tuple[VehicleField, ...] = (
    VehicleField("body_mass", "kg", "mass of the body without the wheels"),
    VehicleField("wheel_mass", "kg", "mass of one wheel"),
    VehicleField("body_inertia_xx", "kg m^2", "body moment of inertia about its own x axis (roll)"),
    VehicleField("body_inertia_yy", "kg m^2", "body moment of inertia about its own y axis (pitch)"),
    VehicleField("body_inertia_zz", "kg m^2", "body moment of inertia about its own z axis (yaw)"),
    VehicleField("wheelbase", "m", "distance between front and rear wheel centres"),
    VehicleField("track", "m", "distance between left and right wheel centres"),
    VehicleField("com_height", "m", "height of the rover's centre of mass above the wheels' lowest points"),
    VehicleField("wheel_radius", "m", "wheel radius r"),
    VehicleField("wheel_width", "m", "wheel width b"),
)
FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in VEHICLE_FIELDS)

#: The wheel's size is passed to the terrain model as one scalar ``Wheel``: it cannot vary per sample.
SCALAR_FIELDS: tuple[str, ...] = ("wheel_radius", "wheel_width")

_BODY_ENVELOPE = (0.44, 0.30, 0.30)  # length, width, height [m] (paper, Section V.A)


def box_inertia(mass: float, length: float, width: float, height: float) -> tuple[float, float, float]:
    """Principal moments of inertia (xx, yy, zz) of a solid box [kg m^2].

    Examples
    --------
    >>> [round(i, 4) for i in box_inertia(12.2, 0.44, 0.30, 0.30)]
    [0.183, 0.2883, 0.2883]
    """
    return (
        mass * (width**2 + height**2) / 12.0,
        mass * (length**2 + height**2) / 12.0,
        mass * (length**2 + width**2) / 12.0,
    )


def wheel_inertia(mass: FloatOrArray, radius: float, width: float) -> tuple[FloatOrArray, FloatOrArray]:
    """Transverse and axial moments of inertia of a solid-cylinder wheel about its centre [kg m^2].

    ``(m (3 r^2 + b^2) / 12, m r^2 / 2)``: about any diameter, and about the axle.

    Examples
    --------
    >>> [round(i, 7) for i in wheel_inertia(0.3, 0.05, 0.06)]
    [0.0002775, 0.000375]
    """
    return mass * (3.0 * radius**2 + width**2) / 12.0, 0.5 * mass * radius**2


_DEFAULT_BODY_MASS = 12.2
_DEFAULT_INERTIA = box_inertia(_DEFAULT_BODY_MASS, *_BODY_ENVELOPE)


@dataclass(frozen=True)
class Vehicle:
    """The rover: masses, inertias and geometry (defaults: the paper's rover, see the module docstring).

    Parameters
    ----------
    body_mass, wheel_mass : float or ndarray
        [kg]. Defaults 12.2 and 0.3, so the rover weighs the paper's 13.4 kg.
    body_inertia_xx, body_inertia_yy, body_inertia_zz : float or ndarray
        Body moments of inertia about its own centre of mass [kg m^2]; defaults: a solid box of the
        default body mass and 0.44 x 0.30 x 0.30 m. They do not follow ``body_mass`` when only that
        is changed (set them too, e.g. with :func:`box_inertia`).
    wheelbase, track : float or ndarray
        Wheel-centre distances front-rear and left-right [m]; defaults 0.33 and 0.24.
    com_height : float or ndarray
        Height of the rover's centre of mass above the wheels' lowest points [m]; default 0.10.
    wheel_radius, wheel_width : float
        [m]; defaults 0.055 and 0.06 (scalars: the terrain model takes one wheel size).

    Examples
    --------
    >>> rover = Vehicle()
    >>> round(rover.total_mass, 6)
    13.4
    >>> rover.replace(wheelbase=0.30).wheelbase
    0.3
    """

    body_mass: FloatOrArray = _DEFAULT_BODY_MASS
    wheel_mass: FloatOrArray = 0.3
    body_inertia_xx: FloatOrArray = _DEFAULT_INERTIA[0]
    body_inertia_yy: FloatOrArray = _DEFAULT_INERTIA[1]
    body_inertia_zz: FloatOrArray = _DEFAULT_INERTIA[2]
    wheelbase: FloatOrArray = 0.33
    track: FloatOrArray = 0.24
    com_height: FloatOrArray = 0.10
    wheel_radius: float = 0.055
    wheel_width: float = 0.06

    @property
    def total_mass(self) -> FloatOrArray:
        """Body plus four wheels [kg]."""
        return self.body_mass + 4.0 * self.wheel_mass

    def replace(self, **changes: Any) -> Vehicle:
        """A copy with some fields changed (:func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)


def vehicle_parameters(vehicle: Vehicle | None = None) -> dict[str, ParameterInfo]:
    """The vehicle fields that may be uncertain, as ParameterInfo with nominals from ``vehicle``.

    Examples
    --------
    >>> info = vehicle_parameters()["body_mass"]
    >>> info.units, info.nominal, info.range_text()
    ('kg', 12.2, '(0, inf)')
    >>> "wheel_radius" in vehicle_parameters()
    False
    """
    vehicle = vehicle or Vehicle()
    return {
        # every vehicle field is a mass, inertia or length: positive
        f.name: ParameterInfo(
            f.name,
            f.units,
            float(np.mean(getattr(vehicle, f.name))),
            f.description,
            lower=0.0,
            lower_inclusive=False,
        )
        for f in VEHICLE_FIELDS
        if f.name not in SCALAR_FIELDS
    }


def get_vehicle(spec: Vehicle | Mapping[str, Any] | None) -> Vehicle:
    """A vehicle from a table of field overrides (``None``: the paper's rover).

    Raises
    ------
    UserInputError
        Unknown field (with a suggestion) or a value that is not a positive finite number.

    Examples
    --------
    >>> get_vehicle({"com_height": 0.12}).com_height
    0.12
    >>> get_vehicle({"wheel_base": 0.3})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: unknown vehicle field 'wheel_base' (did you mean 'wheelbase'?); allowed: ...
    """
    if spec is None:
        return Vehicle()
    if isinstance(spec, Vehicle):
        return spec
    if not isinstance(spec, Mapping):
        raise UserInputError(f"vehicle must be a table of vehicle fields, got {type(spec).__name__}")
    problems = [
        unknown_name_message("vehicle field", str(k), FIELD_NAMES) for k in spec if k not in FIELD_NAMES
    ]
    values: dict[str, float] = {}
    for key, value in spec.items():
        if key not in FIELD_NAMES:
            continue
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not (math.isfinite(number) and number > 0.0):
            problems.append(f"vehicle {key} = {value!r}: must be a positive finite number")
        values[key] = number
    if problems:
        raise UserInputError("; ".join(problems))
    return Vehicle(**values)


@dataclass(frozen=True)
class MassProperties:
    """The rigid rover's mass, inertia and wheel positions, arrays over samples.

    Attributes
    ----------
    mass : ndarray, shape (n,)
        Total mass [kg].
    inertia : ndarray, shape (n, 3, 3)
        Inertia of the whole rover (body and wheels) about its centre of mass, body frame [kg m^2].
    wheel_offsets : ndarray, shape (n, 4, 3)
        Wheel centres relative to the centre of mass, body frame [m].
    wheel_spin_inertia : ndarray, shape (n,)
        One wheel's moment of inertia about its axle [kg m^2].
    """

    mass: npt.NDArray[np.float64]
    inertia: npt.NDArray[np.float64]
    wheel_offsets: npt.NDArray[np.float64]
    wheel_spin_inertia: npt.NDArray[np.float64]


def mass_properties(vehicle: Vehicle, n: int) -> MassProperties:
    """Total mass, inertia about the centre of mass and wheel offsets for ``n`` samples.

    The body's own centre of mass sits above the rover's by ``4 m_w (com_height - r) / m_b`` (the
    wheels hang below); both parts are moved to the common centre with the parallel-axis theorem.

    Examples
    --------
    >>> mp = mass_properties(Vehicle(), 2)
    >>> mp.wheel_offsets[0, 0].round(3).tolist()  # front-left wheel centre
    [0.165, 0.12, -0.045]
    >>> bool(np.allclose(mp.inertia[0], np.diag(np.diag(mp.inertia[0]))))
    True
    """

    def field(name: str) -> npt.NDArray[np.float64]:
        return np.broadcast_to(np.asarray(getattr(vehicle, name), dtype=np.float64), (n,)).copy()

    m_b, m_w = field("body_mass"), field("wheel_mass")
    r, b = float(vehicle.wheel_radius), float(vehicle.wheel_width)
    half_base, half_track = 0.5 * field("wheelbase"), 0.5 * field("track")
    wheel_z = r - field("com_height")  # wheel centre height relative to the centre of mass (< 0)

    offsets = np.empty((n, 4, 3))
    offsets[..., 0] = half_base[:, None] * AXLE_SIGN
    offsets[..., 1] = half_track[:, None] * SIDE_SIGN
    offsets[..., 2] = wheel_z[:, None]
    body_z = -4.0 * m_w * wheel_z / m_b

    eye = np.eye(3)
    inertia = np.zeros((n, 3, 3))
    inertia[:, 0, 0] = field("body_inertia_xx")
    inertia[:, 1, 1] = field("body_inertia_yy")
    inertia[:, 2, 2] = field("body_inertia_zz")
    body_offset = np.zeros((n, 3))
    body_offset[:, 2] = body_z
    inertia += m_b[:, None, None] * _parallel_axis(body_offset)
    transverse, spin = (np.asarray(i, dtype=np.float64) for i in wheel_inertia(m_w, r, b))
    own = transverse[:, None, None] * eye + (spin - transverse)[:, None, None] * np.diag([0.0, 1.0, 0.0])
    for k in range(4):
        inertia += own + m_w[:, None, None] * _parallel_axis(offsets[:, k])
    return MassProperties(
        mass=m_b + 4.0 * m_w, inertia=inertia, wheel_offsets=offsets, wheel_spin_inertia=spin
    )


def _parallel_axis(d: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``|d|^2 I - d d^T`` for offsets ``d`` of shape (n, 3)."""
    return np.einsum("ni,ni->n", d, d)[:, None, None] * np.eye(3) - d[:, :, None] * d[:, None, :]
