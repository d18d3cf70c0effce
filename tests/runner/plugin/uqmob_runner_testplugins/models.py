"""Test backends registered through the ``uqmob.backends`` entry point like any plugin."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey
from uqmob.contract import SAMPLE, STATUS, TIME, WHEEL
from uqmob_analytic.ishigami import Ishigami

WHEELS = ["front_left", "front_right", "rear_left", "rear_right"]


class SlowIshigami(Ishigami):
    """The Ishigami function, sleeping ``sleep_s`` per batch so a study can be killed mid-run."""

    name = "test-slow"
    description = "Ishigami that sleeps per batch (tests only)"

    def __init__(self, sleep_s: float = 0.0) -> None:
        self.sleep_s = float(sleep_s)

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        time.sleep(self.sleep_s)
        return super().simulate(inputs, scenario)


class WarmingIshigami(Ishigami):
    """The Ishigami function with a slow ``warm_up`` that records every call (in ``calls``)."""

    name = "test-warm"
    description = "Ishigami with a slow warm-up (tests only)"
    calls: list[dict[str, Any]] = []  # noqa: RUF012 - shared on purpose: the runner builds its own instance

    def __init__(self, warm_up_s: float = 0.5) -> None:
        self.warm_up_s = float(warm_up_s)

    def warm_up(self, scenario: Mapping[str, Any]) -> None:
        time.sleep(self.warm_up_s)
        WarmingIshigami.calls.append(dict(scenario))


class FlakyIshigami(Ishigami):
    """The Ishigami function failing in three ways for known regions of the inputs.

    - ``x1 > 2``: raises for the whole batch (the runner must isolate the failing samples);
    - ``x2 < -2.5``: returns NaN with status ``ok`` (a silent failure);
    - ``x3 > 2.8``: status ``"diverged"``.
    """

    name = "test-flaky"
    description = "Ishigami that fails for some samples (tests only)"

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        p = self.parameter_values(inputs, scenario)
        if np.any(p["x1"] > 2.0):
            raise ValueError("x1 > 2 is out of range")
        out = super().simulate(inputs, scenario)
        nan = p["x2"] < -2.5
        out["y"] = out["y"].where(~xr.DataArray(nan, dims=SAMPLE, coords={SAMPLE: out[SAMPLE]}))
        status = np.where(p["x3"] > 2.8, "diverged", "ok").astype(object)
        return out.assign({STATUS: (SAMPLE, status)})


class Drift(BaseBackend):
    """A 'rover' drifting in a straight line: known moments, position, orientation and wheel slip.

    ``x = t (1 + 0.1 a)``, ``y = 0.1 b t``, ``roll = 10 + a``, ``yaw = 2 b``,
    ``slip_ratio = 0.3 + 0.01 a (1 + w)``, ``slip_angle = -15 + b`` for wheel ``w = 0..3``;
    ``t`` in ``[0, duration_s]`` with ``n_time`` steps.
    """

    name = "test-drift"
    description = "straight-line drift with analytic statistics (tests only)"
    PARAMETERS = (
        ParameterInfo("a", "1", 0.0, "longitudinal factor"),
        ParameterInfo("b", "1", 0.0, "lateral factor"),
    )
    SCENARIO_KEYS = (
        ScenarioKey("duration_s", "length of the run", 1.0),
        ScenarioKey("n_time", "number of time steps", 11),
    )

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        sc = self.resolve_scenario(scenario)
        p = self.parameter_values(inputs, sc)
        a, b = p["a"][:, None], p["b"][:, None]
        t = np.linspace(0.0, float(sc["duration_s"]), int(sc["n_time"]))[None, :]
        w = np.arange(len(WHEELS))[None, None, :]
        n = inputs.sizes[SAMPLE]
        ones = np.ones_like(t)
        data = {
            "x": ((SAMPLE, TIME), t * (1 + 0.1 * a), {"units": "m", "long_name": "x position"}),
            "y": ((SAMPLE, TIME), 0.1 * b * t, {"units": "m", "long_name": "y position"}),
            "roll": ((SAMPLE, TIME), (10 + a) * ones, {"units": "degree", "long_name": "roll"}),
            "yaw": ((SAMPLE, TIME), 2 * b * ones, {"units": "degree", "long_name": "yaw"}),
            "slip_ratio": (
                (SAMPLE, TIME, WHEEL),
                (0.3 + 0.01 * a[..., None] * (1 + w)) * ones[..., None],
                {"units": "1", "long_name": "slip ratio"},
            ),
            "slip_angle": (
                (SAMPLE, TIME, WHEEL),
                np.broadcast_to((-15 + b)[..., None] * ones[..., None], (n, t.shape[1], len(WHEELS))).copy(),
                {"units": "degree", "long_name": "slip angle"},
            ),
            STATUS: (SAMPLE, np.full(n, "ok", dtype=object)),
        }
        sample = inputs[SAMPLE].values if SAMPLE in inputs.coords else np.arange(n)
        return xr.Dataset(data, coords={SAMPLE: sample, TIME: (TIME, t[0], {"units": "s"}), WHEEL: WHEELS})


class EnvironmentSensitive(Ishigami):
    """The Ishigami function that fails every run while the environment variable
    ``UQMOB_TEST_OUT_OF_MEMORY`` is set: an environmental failure, not the inputs' fault."""

    name = "test-environment"
    description = "Ishigami failing while UQMOB_TEST_OUT_OF_MEMORY is set (tests only)"

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        import os

        if os.environ.get("UQMOB_TEST_OUT_OF_MEMORY"):
            raise MemoryError("out of memory (simulated)")
        return super().simulate(inputs, scenario)
