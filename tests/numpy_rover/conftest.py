"""Shared pieces of the numpy-rover tests: one backend, and a batched system built from a scenario."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pytest

from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.scenario import parse_scenario
from uqmob_numpy_rover.simulation import RoverSystem


@pytest.fixture(scope="session")
def rover() -> NumpyRover:
    return NumpyRover()


@pytest.fixture(scope="session")
def make_system(rover: NumpyRover) -> Callable[..., tuple[RoverSystem, Any]]:
    """``make_system(scenario, n=1, **parameter_arrays)`` -> (RoverSystem, RoverScenario)."""

    def make(scenario: Mapping[str, Any], n: int = 1, **values: Any) -> tuple[RoverSystem, Any]:
        resolved = rover.resolve_scenario(scenario)
        sc = parse_scenario(resolved)
        nominal = {k: np.full(n, p.nominal) for k, p in rover.parameters(resolved).items()}
        nominal.update({k: np.broadcast_to(np.asarray(v, float), (n,)).copy() for k, v in values.items()})
        return rover.build_system(sc, nominal, n), sc

    return make
