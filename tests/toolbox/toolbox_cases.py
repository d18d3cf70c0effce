"""Shared helpers for the toolbox tests: analytic models evaluated on designs directly."""

from __future__ import annotations

import numpy as np
import xarray as xr

from uqmob.parameters import ParameterSpace
from uqmob_analytic import functions

#: Ishigami's exact second-order index S_13 = V_13 / V (a = 7, b = 0.1), from its closed form.
_A, _B = 7.0, 0.1
_V = _A**2 / 8 + _B * np.pi**4 / 5 + _B**2 * np.pi**8 / 18 + 0.5
ISHIGAMI_S13 = _B**2 * np.pi**8 * (1 / 18 - 1 / 50) / _V


def ishigami_space() -> ParameterSpace:
    return ParameterSpace.from_mapping(functions.ishigami_inputs())


def ishigami_outputs(design: xr.Dataset) -> xr.Dataset:
    """The Ishigami function at the design's points, as a backend returns it."""
    x = np.stack([design[n].values for n in ("x1", "x2", "x3")])
    return xr.Dataset(
        {"y": ("sample", functions.ishigami(x), {"units": "1"})}, coords={"sample": design["sample"]}
    )
