"""Shared spaces and analytic models for the UQ tests."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.parameters import ParameterSpace


def space_of(definitions: dict) -> ParameterSpace:
    return ParameterSpace.from_mapping(definitions)


@pytest.fixture
def two_normals() -> ParameterSpace:
    """The paper's two soil parameters, eq. (7)."""
    return space_of(
        {
            "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0, "units": "Pa"},
            "friction_angle": {"distribution": "normal", "mean": 30.0, "std": 3.0, "units": "deg"},
        }
    )


def outputs_of(values: dict[str, np.ndarray], units: str = "1") -> xr.Dataset:
    """Per-sample outputs (first axis = sample) as a backend would return them."""
    variables = {}
    for name, v in values.items():
        v = np.asarray(v)
        dims = ("sample", "time")[: v.ndim]
        variables[name] = (dims, v, {"units": units})
    return xr.Dataset(variables)
