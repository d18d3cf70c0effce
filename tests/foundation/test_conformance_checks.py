"""Each conformance check catches the defect it is for, names itself and says what was wrong."""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest
import xarray as xr

from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey
from uqmob.contract import SAMPLE, STATUS
from uqmob.errors import ConformanceError
from uqmob.testing import ALL_CHECKS, BackendCase, check_backend, parametrize_with_checks
from uqmob_analytic.ishigami import Ishigami


class Linear(BaseBackend):
    """A correct vectorised backend: y = 2a + b, plus a time series. Subclasses break it on purpose."""

    name = "linear"
    description = "y = 2a + b"
    PARAMETERS = (ParameterInfo("a", "m", 1.0, "slope input"), ParameterInfo("b", "m", 0.5, "offset"))
    SCENARIO_KEYS = (ScenarioKey("scale", "multiplies y", 1.0),)

    def outputs(self, a: np.ndarray, b: np.ndarray, scale: float) -> dict[str, Any]:
        y = scale * (2 * a + b)
        return {
            "y": (SAMPLE, y, {"units": "m"}),
            "y_t": ((SAMPLE, "time"), np.outer(y, [0.0, 1.0]), {"units": "m"}),
        }

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        sc = self.resolve_scenario(scenario)
        p = self.parameter_values(inputs, sc)
        n = inputs.sizes[SAMPLE]
        data = self.outputs(p["a"], p["b"], sc["scale"])
        data[STATUS] = (SAMPLE, np.full(n, "ok", dtype=object))
        return xr.Dataset(data, coords={SAMPLE: inputs[SAMPLE].values})


class NoUnits(Linear):
    def outputs(self, a, b, scale):
        out = super().outputs(a, b, scale)
        out["y"] = (SAMPLE, out["y"][1])
        return out


class CamelCase(Linear):
    def outputs(self, a, b, scale):
        out = super().outputs(a, b, scale)
        out["SlipRatio"] = out.pop("y")
        return out


class NanAtNominal(Linear):
    def outputs(self, a, b, scale):
        out = super().outputs(a, b, scale)
        out["y"][1][:] = np.nan
        return out


class Noisy(Linear):
    """Not deterministic: adds fresh noise every call."""

    def outputs(self, a, b, scale):
        out = super().outputs(a, b, scale)
        out["y"] = (SAMPLE, out["y"][1] + np.random.default_rng().normal(size=a.shape), {"units": "m"})
        return out


class Mutating(Linear):
    def simulate(self, inputs, scenario):
        out = super().simulate(inputs, scenario)
        inputs["a"].values[:] = 0.0
        return out


class BatchCoupled(Linear):
    """Each sample's output depends on the batch (a batch mean leaks in)."""

    def outputs(self, a, b, scale):
        out = super().outputs(a, b, scale)
        out["y"] = (SAMPLE, out["y"][1] + a.mean(), {"units": "m"})
        return out


class OrderDependent(Linear):
    """Output depends on position in the batch, but is the same for a batch of one."""

    def outputs(self, a, b, scale):
        out = super().outputs(a, b, scale)
        out["y"] = (SAMPLE, out["y"][1] + np.arange(a.size) * (a - a[0]), {"units": "m"})
        return out


class Unpicklable(Linear):
    def __init__(self) -> None:
        self.lock = threading.Lock()


class AcceptsAnything(Linear):
    def check_inputs(self, inputs, scenario=None):
        pass

    def parameter_values(self, inputs, scenario=None):
        return {name: np.asarray(inputs[name].values, float) for name in ("a", "b")}


class IgnoresScenario(Linear):
    def resolve_scenario(self, scenario):
        return {"scale": (scenario or {}).get("scale", 1.0)}


class NoDescription(Linear):
    description = ""


class LosesSampleCoord(Linear):
    def simulate(self, inputs, scenario):
        return super().simulate(inputs, scenario).assign_coords({SAMPLE: np.arange(inputs.sizes[SAMPLE])})


class NominalNotANumber(Linear):
    PARAMETERS = (ParameterInfo("a", "m", "zero", "slope input"), ParameterInfo("b", "m", 0.5, "offset"))  # type: ignore[arg-type]


class TimeDependsOnBatch(Linear):
    """Its time grid depends on the batch size: one-by-one runs have another grid than the batch."""

    def simulate(self, inputs, scenario):
        out = super().simulate(inputs, scenario)
        return out.assign_coords(time=[0.0, float(inputs.sizes[SAMPLE])])


class Declared(Linear):
    """Declares its outputs (the optional ``output_template``), correctly."""

    def output_template(self, scenario):
        empty = np.empty(0)
        return xr.Dataset(
            {
                "y": (SAMPLE, empty, {"units": "m"}),
                "y_t": ((SAMPLE, "time"), np.empty((0, 2)), {"units": "m"}),
            },
            coords={SAMPLE: empty},
        ).assign({STATUS: (SAMPLE, np.empty(0, dtype=object))})


class DeclaresOtherUnits(Declared):
    def output_template(self, scenario):
        out = super().output_template(scenario)
        out["y_t"].attrs["units"] = "mm"
        return out


class DeclaresOtherSize(Declared):
    def output_template(self, scenario):
        out = super().output_template(scenario)
        return out.assign(y_t=(("sample", "time"), np.empty((0, 3)), {"units": "m"}))  # 2 returned


class DeclaresOtherTimes(Declared):
    def output_template(self, scenario):
        return super().output_template(scenario).assign_coords(time=[0.0, 0.5])  # it returns none


BROKEN = [
    (NoUnits, "check_output_schema", "variable 'y' has no attrs['units']"),
    (CamelCase, "check_output_schema", "'SlipRatio' is not snake_case"),
    (LosesSampleCoord, "check_output_schema", "`sample` coordinate"),
    (NanAtNominal, "check_finite_at_nominal", "failed"),
    (Noisy, "check_deterministic", "two runs of the same inputs differ"),
    (Mutating, "check_inputs_not_mutated", "modified its inputs"),
    (BatchCoupled, "check_batch_equals_one_by_one", "'y': differs at index"),
    (OrderDependent, "check_sample_order_invariant", "'y': differs"),
    (Unpicklable, "check_pickles", "cannot be pickled"),
    (AcceptsAnything, "check_rejects_unknown_parameter", "accepted silently"),
    (IgnoresScenario, "check_rejects_unknown_scenario_key", "accepted silently"),
    (NoDescription, "check_declares_parameters", "description"),
    (NominalNotANumber, "check_declares_parameters", "a finite nominal"),
    (TimeDependsOnBatch, "check_batch_equals_one_by_one", "coordinate 'time' differs"),
    (DeclaresOtherUnits, "check_output_template", "'y_t': declared dims ('sample', 'time'), units 'mm'"),
    (DeclaresOtherTimes, "check_output_template", "the 'time' coordinate declared differs"),
    (DeclaresOtherSize, "check_output_template", "dim 'time': size 3 declared, 2 returned"),
]


def test_the_reference_backend_passes_every_check() -> None:
    check_backend(Linear())
    check_backend(Declared())  # with a correct output_template


@pytest.mark.parametrize(("cls", "check_name", "says"), BROKEN, ids=[c.__name__ for c, _, _ in BROKEN])
def test_a_broken_backend_fails_the_named_check(cls: type, check_name: str, says: str) -> None:
    check = next(c for c in ALL_CHECKS if c.__name__ == check_name)
    with pytest.raises(ConformanceError) as info:
        check(BackendCase(cls()))
    message = str(info.value)
    assert message.startswith(f"{check_name}: backend 'linear': ")
    assert says in message


def test_every_check_is_exercised_by_a_broken_backend() -> None:
    assert {name for _, name, _ in BROKEN} == {c.__name__ for c in ALL_CHECKS}


def test_check_backend_stops_at_the_first_failure_with_its_name() -> None:
    with pytest.raises(ConformanceError, match=r"^check_pickles"):
        check_backend(Unpicklable())


@parametrize_with_checks([Ishigami(), BackendCase(Linear(), scenario={"scale": 3.0})])
def test_decorator_runs_each_check_as_its_own_test(case: BackendCase, check) -> None:
    check(case)


@parametrize_with_checks([Unpicklable()], expected_failures={"check_pickles": "holds a lock"})
def test_known_failures_are_strict_xfails(case: BackendCase, check) -> None:
    check(case)
