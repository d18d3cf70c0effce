"""Soil parameter sets: the paper's two soils as presets, or any soil given as numbers.

A :class:`Soil` holds the terramechanics parameters of eqs. (23)-(24) of the paper. Each numeric
field is a float or a numpy array broadcastable to the wheel-state shape, so a batch of uncertain
soils (one per Monte Carlo sample) is one ``Soil`` whose fields are arrays of shape ``(samples, 1)``.

The presets come from Tables I-II of the paper (means of Table I for cohesion and friction angle).
Table I prints the lunar simulant's cohesion as 8.0 kPa; the source model (Ishigami et al., J. Field
Robotics 24(3), 2007) gives 0.8 kPa for its lunar simulant, and 0.8 kPa x k_c = 1.71 gives that
paper's 1368 Pa. We keep the paper's printed 8.0 kPa so the paper's studies are reproduced as
published; ``get_soil({"preset": "lunar-simulant", "cohesion": 800.0})`` gives the JFR reading.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from uqmob.backend import ParameterInfo
from uqmob.errors import UserInputError, unknown_name_message

FloatOrArray = float | npt.NDArray[np.float64]
PressureSinkage = Literal["reece", "bekker"]
PRESSURE_SINKAGE_FORMS: tuple[str, ...] = ("reece", "bekker")


class SoilError(UserInputError):
    """A soil preset or soil table is not valid."""


def check_pressure_sinkage(pressure_sinkage: str) -> None:
    """Raise :class:`SoilError` unless ``pressure_sinkage`` is ``"reece"`` or ``"bekker"``."""
    if pressure_sinkage not in PRESSURE_SINKAGE_FORMS:
        raise SoilError(
            unknown_name_message("pressure_sinkage form", pressure_sinkage, PRESSURE_SINKAGE_FORMS)
        )


@dataclass(frozen=True)
class Soil:
    """Terramechanics parameters of one soil (or of a batch of soils, as arrays).

    Parameters
    ----------
    cohesion : float or ndarray
        Cohesion c [Pa].
    friction_angle : float or ndarray
        Internal friction angle phi [deg].
    k_c : float or ndarray
        Cohesive pressure-sinkage modulus: dimensionless in the Reece form, N/m^(n+1) in the Bekker form.
    k_phi : float or ndarray
        Frictional pressure-sinkage modulus: dimensionless (Reece) or N/m^(n+2) (Bekker).
    density : float or ndarray
        Bulk density rho [kg/m^3]; the model uses the weight density rho*g.
    sinkage_exponent : float or ndarray
        Pressure-sinkage exponent n [1].
    shear_modulus_x, shear_modulus_y : float or ndarray
        Janosi-Hanamoto shear deformation moduli k_x, k_y [m].
    pressure_sinkage : {"reece", "bekker"}
        Which pressure-sinkage law the moduli belong to.
    name, description : str
        Labels for reports.

    Raises
    ------
    SoilError
        A value that is not a finite number in its range (see :func:`soil_value_problems`),
        naming the field and, for an array, the first bad index and value.

    Notes
    -----
    The values are checked once, here, when the soil is built (also by :meth:`replace`): one
    vectorised min/max per array field, so the terrain models' ``forces``, called thousands of
    times per rover run, do not check them again. An array changed in place after the soil was
    built is not re-checked: build a new soil (``soil.replace(cohesion=...)``) instead.

    Examples
    --------
    >>> soil = get_soil("toyoura-sand")
    >>> soil.friction_angle, soil.pressure_sinkage
    (38.0, 'reece')
    >>> soil.replace(cohesion=0.0).cohesion
    0.0
    >>> soil.replace(cohesion=np.array([80.0, -1.0, 90.0]))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob_terramechanics.soil.SoilError: soil cohesion[1] = -1.0: must be a finite number in [0, inf)...
    """

    cohesion: FloatOrArray
    friction_angle: FloatOrArray
    k_c: FloatOrArray
    k_phi: FloatOrArray
    density: FloatOrArray
    sinkage_exponent: FloatOrArray
    shear_modulus_x: FloatOrArray
    shear_modulus_y: FloatOrArray
    pressure_sinkage: PressureSinkage = "reece"
    name: str = "custom"
    description: str = ""

    def __post_init__(self) -> None:
        problems = soil_value_problems(self)
        if problems:
            raise SoilError("; ".join(problems))

    def replace(self, **changes: Any) -> Soil:
        """A copy with some fields changed (:func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)


# (lower bound, lower inclusive, upper bound): what each number must satisfy to make physical sense.
_RANGES: dict[str, tuple[float, bool, float]] = {
    "cohesion": (0.0, True, math.inf),
    "friction_angle": (0.0, True, 90.0),
    "k_c": (0.0, True, math.inf),
    "k_phi": (0.0, True, math.inf),
    "density": (0.0, False, math.inf),
    "sinkage_exponent": (0.0, False, math.inf),
    "shear_modulus_x": (0.0, False, math.inf),
    "shear_modulus_y": (0.0, False, math.inf),
}


def soil_value_problems(soil: Soil) -> list[str]:
    """Every numeric field of ``soil`` that is not a finite number in its range, as messages.

    Ranges: cohesion, k_c, k_phi in [0, inf); friction_angle in [0, 90) deg; density,
    sinkage_exponent, shear_modulus_x, shear_modulus_y in (0, inf). One vectorised min/max per
    array field; the index of the first bad element is only searched for when there is one.

    Examples
    --------
    >>> soil_value_problems(get_soil("lunar-simulant"))
    []
    """
    problems = []
    if soil.pressure_sinkage not in PRESSURE_SINKAGE_FORMS:
        problems.append(
            unknown_name_message("pressure_sinkage form", soil.pressure_sinkage, PRESSURE_SINKAGE_FORMS)
        )
    for key in _RANGES:
        problem = _range_problem(key, getattr(soil, key))
        if problem:
            problems.append(problem)
    return problems


def _allowed(key: str) -> str:
    low, inclusive, high = _RANGES[key]
    return f"must be a finite number in {'[' if inclusive else '('}{low:g}, {high:g})"


def _in_range(key: str, number: float) -> bool:
    low, inclusive, high = _RANGES[key]
    # NaN fails every comparison, and high is exclusive, so this also rejects NaN and +-inf.
    return (number >= low if inclusive else number > low) and number < high


def _range_problem(key: str, value: Any) -> str | None:
    """None if ``value`` (a number or an array of numbers) is in the range of field ``key``."""
    if isinstance(value, int | float) and not isinstance(value, bool):  # the common scalar case
        return None if _in_range(key, float(value)) else f"soil {key} = {value!r}: {_allowed(key)}"
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        return f"soil {key} = {value!r}: must be a number or an array of numbers"
    if array.size == 0 or (_in_range(key, float(array.min())) and _in_range(key, float(array.max()))):
        return None
    low, inclusive, high = _RANGES[key]
    with np.errstate(invalid="ignore"):
        ok = ((array >= low) if inclusive else (array > low)) & (array < high)
    bad = np.flatnonzero(~ok)
    if array.ndim == 0:
        return f"soil {key} = {array.item()!r}: {_allowed(key)}"
    index = ", ".join(str(int(i)) for i in np.unravel_index(bad[0], array.shape))
    return (
        f"soil {key}[{index}] = {array.flat[bad[0]].item()!r}: {_allowed(key)} "
        f"({bad.size} of {array.size} values)"
    )


@dataclass(frozen=True)
class SoilField:
    """Name, units and meaning of one numeric soil field."""

    name: str
    units: str
    description: str


def soil_fields(pressure_sinkage: str = "reece") -> tuple[SoilField, ...]:
    """The numeric fields of :class:`Soil` with units and descriptions.

    The units of ``k_c`` and ``k_phi`` depend on the pressure-sinkage form; ``n`` in the units is
    the sinkage exponent.

    Examples
    --------
    >>> [f.name for f in soil_fields()][:3]
    ['cohesion', 'friction_angle', 'k_c']
    >>> {f.name: f.units for f in soil_fields("bekker")}["k_phi"]
    'N/m^(n+2)'
    """
    check_pressure_sinkage(pressure_sinkage)
    bekker = pressure_sinkage == "bekker"
    return (
        SoilField("cohesion", "Pa", "soil cohesion c"),
        SoilField("friction_angle", "deg", "internal friction angle phi"),
        SoilField("k_c", "N/m^(n+1)" if bekker else "1", "cohesive pressure-sinkage modulus k_c"),
        SoilField("k_phi", "N/m^(n+2)" if bekker else "1", "frictional pressure-sinkage modulus k_phi"),
        SoilField("density", "kg/m^3", "soil bulk density rho"),
        SoilField("sinkage_exponent", "1", "pressure-sinkage exponent n"),
        SoilField("shear_modulus_x", "m", "longitudinal shear deformation modulus k_x"),
        SoilField("shear_modulus_y", "m", "lateral shear deformation modulus k_y"),
    )


NUMERIC_FIELDS: tuple[str, ...] = tuple(f.name for f in soil_fields())


def soil_parameters(soil: Soil) -> dict[str, ParameterInfo]:
    """Each numeric soil field as a :class:`uqmob.backend.ParameterInfo`, nominal from ``soil``.

    Examples
    --------
    >>> info = soil_parameters(get_soil("lunar-simulant"))["cohesion"]
    >>> info.units, info.nominal, info.range_text()
    ('Pa', 8000.0, '[0, inf)')
    """
    return {
        f.name: ParameterInfo(
            f.name,
            f.units,
            float(np.mean(getattr(soil, f.name))),
            f.description,
            lower=_RANGES[f.name][0],
            lower_inclusive=_RANGES[f.name][1],
            upper=None if math.isinf(_RANGES[f.name][2]) else _RANGES[f.name][2],
            upper_inclusive=False,  # every upper bound of _RANGES is exclusive
        )
        for f in soil_fields(soil.pressure_sinkage)
    }


SOIL_PRESETS: dict[str, Soil] = {
    "lunar-simulant": Soil(
        cohesion=8000.0,
        friction_angle=37.2,
        k_c=1.71,
        k_phi=4754.7,
        density=1700.0,
        sinkage_exponent=1.0,
        shear_modulus_x=0.104,
        shear_modulus_y=0.031,
        name="lunar-simulant",
        description=(
            "Case A of the paper, lunar regolith simulant (Tables I-II; cohesion 8.0 kPa as printed, "
            "J. Field Robotics 2007 gives 0.8 kPa)"
        ),
    ),
    "toyoura-sand": Soil(
        cohesion=80.0,
        friction_angle=38.0,
        k_c=0.0,
        k_phi=1203.5,
        density=1490.5,
        sinkage_exponent=1.7,
        shear_modulus_x=0.077,
        shear_modulus_y=0.031,
        name="toyoura-sand",
        description="Case B of the paper, cohesionless Toyoura sand (Tables I-II)",
    ),
}


def get_soil(spec: str | Mapping[str, Any] | Soil) -> Soil:
    """A soil from a preset name, a table of numbers, or a :class:`Soil` (returned as is).

    A table gives every numeric field, or names a ``preset`` and overrides some fields; it may set
    ``pressure_sinkage``, ``name`` and ``description``.

    Raises
    ------
    SoilError
        Unknown preset, unknown or missing key, or a value that is not a finite number in range.

    Examples
    --------
    >>> get_soil("lunar-simulant").cohesion
    8000.0
    >>> get_soil({"preset": "lunar-simulant", "cohesion": 800.0}).cohesion
    800.0
    >>> get_soil("toyoura")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob_terramechanics.soil.SoilError: unknown soil preset 'toyoura' (did you mean 'toyoura-sand'?)...
    """
    if isinstance(spec, Soil):
        return spec
    if isinstance(spec, str):
        if spec not in SOIL_PRESETS:
            raise SoilError(unknown_name_message("soil preset", spec, SOIL_PRESETS))
        return SOIL_PRESETS[spec]
    if not isinstance(spec, Mapping):
        raise SoilError(f"soil must be a preset name or a table of numbers, got {type(spec).__name__}")
    return _soil_from_table(spec)


_TEXT_KEYS = ("pressure_sinkage", "name", "description")


def _soil_from_table(table: Mapping[str, Any]) -> Soil:
    allowed = (*NUMERIC_FIELDS, *_TEXT_KEYS, "preset")
    problems = [unknown_name_message("soil key", str(k), allowed) for k in table if k not in allowed]
    values: dict[str, Any] = {}
    if "preset" in table:
        base = get_soil(str(table["preset"]))
        values = {f.name: getattr(base, f.name) for f in dataclasses.fields(Soil)}
        values["name"] = f"{base.name} (modified)" if set(table) - {"preset"} else base.name
    for key in NUMERIC_FIELDS:
        if key in table:
            values[key] = table[key]
        if key not in values:
            problems.append(f"soil table is missing {key!r}")
    for key in _TEXT_KEYS:
        if key in table:
            values[key] = str(table[key])
    problems += _value_problems(values)
    if problems:
        raise SoilError("; ".join(problems))
    for key in NUMERIC_FIELDS:
        values[key] = float(values[key])
    return Soil(**values)


def _value_problems(values: Mapping[str, Any]) -> list[str]:
    problems = []
    for key in _RANGES:
        if key not in values:
            continue
        value = values[key]
        try:
            number = float(value)
        except (TypeError, ValueError):
            problems.append(f"soil {key} = {value!r}: must be a number")
            continue
        if not _in_range(key, number):
            problems.append(f"soil {key} = {value!r}: {_allowed(key)}")
    if "pressure_sinkage" in values:
        form = values["pressure_sinkage"]
        if form not in PRESSURE_SINKAGE_FORMS:
            problems.append(unknown_name_message("pressure_sinkage form", form, PRESSURE_SINKAGE_FORMS))
    return problems
