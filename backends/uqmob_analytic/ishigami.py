"""The Ishigami function as a backend: three inputs, known mean, variance and Sobol indices.

``y = sin(x1) + a sin(x2)^2 + b x3^4 sin(x1)`` with ``x_i ~ U(-pi, pi)``; defaults a = 7, b = 0.1.
It also returns a short time series ``y_t = y * t`` so time-dependent code paths are exercised.
The function and its exact statistics are those of :mod:`uqmob_analytic.functions`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey
from uqmob.contract import SAMPLE, STATUS, TIME
from uqmob.errors import ScenarioError
from uqmob_analytic.functions import ishigami, ishigami_statistics


class Ishigami(BaseBackend):
    """Vectorised Ishigami function; inputs in radians.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = Ishigami().simulate(xr.Dataset({"x1": ("sample", [0.0]), "x2": ("sample", [0.0])}), {})
    >>> float(ds["y"][0])
    0.0
    """

    name = "ishigami"
    description = "Ishigami test function (3 inputs, analytic moments and Sobol indices)"
    PARAMETERS = (
        ParameterInfo("x1", "rad", 0.0, "first input, uniform on [-pi, pi] in the classic benchmark"),
        ParameterInfo("x2", "rad", 0.0, "second input"),
        ParameterInfo("x3", "rad", 0.0, "third input"),
    )
    SCENARIO_KEYS = (
        ScenarioKey("a", "coefficient of sin(x2)^2", 7.0),
        ScenarioKey("b", "coefficient of x3^4 sin(x1)", 0.1),
        ScenarioKey("n_time", "number of time steps of the y_t series", 5),
    )

    def resolve_scenario(self, scenario: Mapping[str, Any] | None) -> dict[str, Any]:
        """Defaults filled in; ``a`` and ``b`` finite numbers, ``n_time`` an integer >= 1.

        Examples
        --------
        >>> Ishigami().resolve_scenario({"a": 7})
        {'a': 7.0, 'b': 0.1, 'n_time': 5}
        >>> Ishigami().resolve_scenario({"n_time": 2.5})
        Traceback (most recent call last):
        ...
        uqmob.errors.ScenarioError: ishigami: n_time = 2.5: must be an integer >= 1
        """
        resolved = super().resolve_scenario(scenario)
        problems = []
        for key in ("a", "b"):
            value = resolved[key]
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                problems.append(f"{self.name}: {key} = {value!r}: must be a finite number")
            else:
                resolved[key] = float(value)
        n_time = resolved["n_time"]
        if isinstance(n_time, bool) or not isinstance(n_time, int) or n_time < 1:
            problems.append(f"{self.name}: n_time = {n_time!r}: must be an integer >= 1")
        if problems:
            raise ScenarioError("\n".join(problems))
        return resolved

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        sc = self.resolve_scenario(scenario)
        p = self.parameter_values(inputs, sc)
        y = ishigami([p["x1"], p["x2"], p["x3"]], sc["a"], sc["b"])
        t = np.linspace(0.0, 1.0, int(sc["n_time"]))
        n = inputs.sizes[SAMPLE]
        sample = inputs[SAMPLE].values if SAMPLE in inputs.coords else np.arange(n)
        return xr.Dataset(
            {
                "y": (SAMPLE, y, {"units": "1", "long_name": "Ishigami function"}),
                "y_t": (
                    (SAMPLE, TIME),
                    y[:, None] * t[None, :],
                    {"units": "1", "long_name": "y scaled by t"},
                ),
                STATUS: (SAMPLE, np.full(n, "ok", dtype=object)),
            },
            coords={SAMPLE: sample, TIME: (TIME, t, {"units": "s"})},
        )

    @staticmethod
    def analytic(a: float = 7.0, b: float = 0.1) -> dict[str, Any]:
        """Mean, variance and first/total Sobol indices for x_i ~ U(-pi, pi), by input name.

        Examples
        --------
        >>> exact = Ishigami.analytic()
        >>> exact["mean"], round(exact["total"]["x3"], 4)
        (3.5, 0.2437)
        """
        exact = ishigami_statistics(a, b)
        names = [info.name for info in Ishigami.PARAMETERS]
        return {
            "mean": exact.mean,
            "variance": exact.variance,
            "first": dict(zip(names, exact.first.tolist(), strict=True)),
            "total": dict(zip(names, exact.total.tolist(), strict=True)),
        }
