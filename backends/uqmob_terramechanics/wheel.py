"""The rigid wheel: radius and width."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from uqmob.errors import UserInputError


@dataclass(frozen=True)
class Wheel:
    """A rigid cylindrical wheel.

    Parameters
    ----------
    radius : float
        Wheel radius r [m].
    width : float
        Wheel width b [m].

    Examples
    --------
    >>> PAPER_WHEEL
    Wheel(radius=0.055, width=0.06)
    >>> Wheel(0.1, -0.02)
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: wheel width = -0.02 m: must be a positive finite number
    """

    radius: float
    width: float

    def __post_init__(self) -> None:
        # A wheel is two numbers set once per study, so it is checked where it is made; any real
        # number type (numpy's too) is stored as a float, a bool is not a size.
        for name in ("radius", "width"):
            value = getattr(self, name)
            if not (
                isinstance(value, numbers.Real)
                and not isinstance(value, bool | np.bool_)
                and 0.0 < float(value) < math.inf
            ):
                raise UserInputError(f"wheel {name} = {value!r} m: must be a positive finite number")
            object.__setattr__(self, name, float(value))


PAPER_WHEEL = Wheel(radius=0.055, width=0.06)
"""The paper's wheel: diameter 0.11 m, width 0.06 m (Section V.A)."""
