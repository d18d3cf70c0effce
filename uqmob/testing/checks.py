"""Conformance checks every backend must pass.

Each check is a plain function taking a :class:`BackendCase` and raising
:class:`~uqmob.errors.ConformanceError` that names the check and says what was wrong.
"""

from __future__ import annotations

import copy
import math
import pickle
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from uqmob.backend import Backend, ParameterInfo, ScenarioKey
from uqmob.contract import SAMPLE, STATUS, contract_problems, is_snake_case, ok_mask
from uqmob.errors import ConformanceError, UserInputError

UNKNOWN_PARAMETER = "not_a_real_parameter_xyz"
UNKNOWN_SCENARIO_KEY = "not_a_real_scenario_key_xyz"


@dataclass
class BackendCase:
    """A backend together with the scenario and inputs the checks run it on.

    Parameters
    ----------
    backend
        The constructed backend.
    scenario
        A cheap, valid scenario; default ``backend.example_scenario()`` when the backend has one,
        else ``{}``.
    inputs
        A few samples to run; default: four samples around the nominal values (see
        :func:`example_inputs`).
    rtol, atol
        Tolerance for "the same outputs" (batch versus one-by-one, sample order, pickling).
    """

    backend: Backend
    scenario: Mapping[str, Any] | None = None
    inputs: xr.Dataset | None = None
    rtol: float = 1e-9
    atol: float = 1e-12
    _cache: dict[str, xr.Dataset] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.scenario is None:
            example = getattr(self.backend, "example_scenario", None)
            self.scenario = dict(example()) if callable(example) else {}
        if self.inputs is None:
            self.inputs = example_inputs(self.backend, self.scenario)

    @property
    def name(self) -> str:
        return str(getattr(self.backend, "name", "") or type(self.backend).__name__)

    def run(self, inputs: xr.Dataset | None = None) -> xr.Dataset:
        """Simulate ``inputs`` (default: the case's inputs; that result is cached)."""
        if inputs is None:
            if "default" not in self._cache:
                assert self.inputs is not None
                self._cache["default"] = self.backend.simulate(self.inputs, dict(self.scenario or {}))
            return self._cache["default"]
        return self.backend.simulate(inputs, dict(self.scenario or {}))


def example_inputs(backend: Backend, scenario: Mapping[str, Any] | None = None, n: int = 4) -> xr.Dataset:
    """``n`` samples near the nominal values, with a non-trivial ``sample`` coordinate.

    Every parameter is moved by a few percent (a small absolute step where its nominal is 0), so
    that the checks see samples that differ. A backend can override this with an
    ``example_inputs(n)`` method returning valid inputs.

    Examples
    --------
    >>> from uqmob_analytic.ishigami import Ishigami
    >>> example_inputs(Ishigami())["x1"].values.round(3).tolist()
    [-0.03, 0.0, 0.03, 0.015]
    """
    own = getattr(backend, "example_inputs", None)
    if callable(own):
        return own(n)  # type: ignore[no-any-return]
    steps = np.array([-1.0, 0.0, 1.0, 0.5, -0.5, 0.25][:n] + [0.1] * max(0, n - 6)) * 0.03
    data = {}
    for name, info in backend.parameters(scenario).items():
        try:
            nominal = float(info.nominal)
        except (TypeError, ValueError):  # the check that covers it says so, rather than a bare error
            label = getattr(backend, "name", "") or type(backend).__name__
            raise ConformanceError(
                f"check_declares_parameters: backend {label!r}: "
                f"parameter {name!r} needs units (str), a finite nominal and a description; "
                f"nominal is {info.nominal!r}"
            ) from None
        values = nominal * (1.0 + steps) if nominal != 0.0 else nominal + steps
        data[name] = (SAMPLE, values, {"units": info.units})
    return xr.Dataset(data, coords={SAMPLE: np.arange(10, 10 + n)})


def _fail(check: str, case: BackendCase, what: str) -> ConformanceError:
    return ConformanceError(f"{check}: backend {case.name!r}: {what}")


def _differences(a: xr.Dataset, b: xr.Dataset, rtol: float, atol: float) -> list[str]:
    """Human-readable list of the ways two output datasets differ (empty when equal)."""
    if set(a.data_vars) != set(b.data_vars):
        return [f"variables differ: {sorted(map(str, a.data_vars))} vs {sorted(map(str, b.data_vars))}"]
    out = []
    for name in a.data_vars:
        va, vb = a[name], b[name]
        if va.dims != vb.dims or va.shape != vb.shape:
            out.append(f"{name!r}: dims/shape {va.dims}{va.shape} vs {vb.dims}{vb.shape}")
            continue
        if not np.issubdtype(va.dtype, np.number):
            if not np.array_equal(va.values, vb.values):
                out.append(f"{name!r}: values differ")
            continue
        x, y = np.asarray(va.values, float), np.asarray(vb.values, float)
        close = np.isclose(x, y, rtol=rtol, atol=atol, equal_nan=True)
        if not close.all():
            with np.errstate(invalid="ignore", divide="ignore"):
                rel = np.nanmax(np.abs(x - y) / np.maximum(np.abs(y), atol))
            first = np.unravel_index(np.argmin(close), close.shape)
            out.append(
                f"{name!r}: differs at index {tuple(int(i) for i in first)} "
                f"({x[first]!r} vs {y[first]!r}; max relative difference {rel:.3g} > rtol {rtol:g})"
            )
    return out


def check_declares_parameters(case: BackendCase) -> None:
    """Parameters and scenario keys are declared with snake_case names, units, nominal, description."""
    name = "check_declares_parameters"
    params = case.backend.parameters(case.scenario)
    if not isinstance(params, Mapping) or not params:
        raise _fail(name, case, f"parameters() must return a non-empty mapping, got {params!r}")
    for key, p in params.items():
        if not isinstance(p, ParameterInfo) or p.name != key:
            raise _fail(name, case, f"parameter {key!r} must be a ParameterInfo named {key!r}, got {p!r}")
        if not is_snake_case(key):
            raise _fail(name, case, f"parameter {key!r} is not snake_case")
        try:
            nominal_ok = not isinstance(p.nominal, bool) and math.isfinite(float(p.nominal))
        except (TypeError, ValueError):  # e.g. nominal "zero": a finding, not a crash of the check
            nominal_ok = False
        if not isinstance(p.units, str) or not nominal_ok or not p.description:
            raise _fail(
                name, case, f"parameter {key!r} needs units (str), a finite nominal and a description"
            )
    keys = case.backend.scenario_keys()
    if not isinstance(keys, Mapping):
        raise _fail(name, case, f"scenario_keys() must return a mapping, got {keys!r}")
    for key, k in keys.items():
        if not isinstance(k, ScenarioKey) or k.name != key or not is_snake_case(key):
            raise _fail(name, case, f"scenario key {key!r} must be a snake_case ScenarioKey named {key!r}")
    if not getattr(case.backend, "name", "") or not getattr(case.backend, "description", ""):
        raise _fail(name, case, "the backend class needs a `name` and a one-line `description`")


def check_output_schema(case: BackendCase) -> None:
    """The output follows the data contract: dim sample, snake_case names, units, valid status."""
    out = case.run()
    assert case.inputs is not None
    problems = contract_problems(out, n_samples=case.inputs.sizes[SAMPLE])
    if problems:
        raise _fail("check_output_schema", case, "; ".join(problems))
    if SAMPLE in case.inputs.coords and (
        SAMPLE not in out.coords or not np.array_equal(out[SAMPLE].values, case.inputs[SAMPLE].values)
    ):
        raise _fail("check_output_schema", case, "the output must carry the inputs' `sample` coordinate")


def check_output_template(case: BackendCase) -> None:
    """A backend's optional ``output_template`` is what ``simulate`` returns, without samples.

    Same variables with the same dims and units, the same coordinates on every other dim (times,
    wheel names), and a ``sample`` dim of size 0. Skipped (passes) for a backend without one.
    """
    name = "check_output_template"
    template_of = getattr(case.backend, "output_template", None)
    if not callable(template_of):
        return
    template = template_of(case.scenario)
    if not isinstance(template, xr.Dataset) or template.sizes.get(SAMPLE, -1) != 0:
        raise _fail(name, case, "output_template() must return a Dataset whose `sample` dim has size 0")
    out = case.run()
    if set(template.data_vars) != set(out.data_vars):
        raise _fail(
            name,
            case,
            f"variables {sorted(map(str, template.data_vars))} declared, "
            f"{sorted(map(str, out.data_vars))} returned",
        )
    for var in out.data_vars:
        declared, got = template[var], out[var]
        if declared.dims != got.dims or declared.attrs.get("units") != got.attrs.get("units"):
            raise _fail(
                name,
                case,
                f"{var!r}: declared dims {declared.dims}, units {declared.attrs.get('units')!r}; "
                f"returned {got.dims}, {got.attrs.get('units')!r}",
            )
    for dim in sorted(map(str, (set(out.dims) | set(template.dims)) - {SAMPLE})):
        if template.sizes.get(dim) != out.sizes.get(dim):
            raise _fail(
                name,
                case,
                f"dim {dim!r}: size {template.sizes.get(dim)} declared, {out.sizes.get(dim)} returned",
            )
        has_declared, has_got = dim in template.coords, dim in out.coords
        if has_declared != has_got or (has_got and not np.array_equal(template[dim].values, out[dim].values)):
            raise _fail(name, case, f"the {dim!r} coordinate declared differs from the one returned")


def check_finite_at_nominal(case: BackendCase) -> None:
    """Runs at (and near) the nominal inputs succeed with finite outputs."""
    out = case.run()
    ok = ok_mask(out).values
    if not ok.all():
        bad = np.flatnonzero(~ok).tolist()
        status = out[STATUS].values[bad].tolist() if STATUS in out else ["non-finite output"] * len(bad)
        raise _fail("check_finite_at_nominal", case, f"samples at positions {bad} failed: {status}")


def check_deterministic(case: BackendCase) -> None:
    """The same inputs give the same outputs."""
    again = case.run(case.inputs)
    diffs = _differences(again, case.run(), rtol=0.0, atol=0.0)
    if diffs:
        raise _fail("check_deterministic", case, "two runs of the same inputs differ: " + "; ".join(diffs))


def check_inputs_not_mutated(case: BackendCase) -> None:
    """simulate() leaves its inputs Dataset and scenario mapping untouched."""
    assert case.inputs is not None
    inputs = case.inputs.copy(deep=True)
    scenario = copy.deepcopy(dict(case.scenario or {}))
    before_inputs, before_scenario = inputs.copy(deep=True), copy.deepcopy(scenario)
    case.backend.simulate(inputs, scenario)
    if not inputs.identical(before_inputs):
        raise _fail("check_inputs_not_mutated", case, "simulate() modified its inputs Dataset")
    if scenario != before_scenario:
        raise _fail("check_inputs_not_mutated", case, "simulate() modified its scenario mapping")


def check_batch_equals_one_by_one(case: BackendCase) -> None:
    """A batch gives the same outputs as the same samples run one at a time."""
    assert case.inputs is not None
    batch = case.run()
    singles = [case.run(case.inputs.isel({SAMPLE: [i]})) for i in range(case.inputs.sizes[SAMPLE])]
    joined = xr.concat(
        singles, dim=SAMPLE, data_vars="all", coords="minimal", compat="override", join="override"
    )
    diffs = _differences(batch, joined, case.rtol, case.atol)
    # the singles were joined by position, so compare the coordinates of the other dims too
    for single in singles:
        for coord_name, coord in single.coords.items():
            if SAMPLE in coord.dims:
                continue
            if coord_name not in batch.coords:
                diffs.append(f"coordinate {coord_name!r} of a single run is missing from the batch")
            elif coord.shape != batch[coord_name].shape or not np.array_equal(
                np.asarray(coord.values), np.asarray(batch[coord_name].values)
            ):
                diffs.append(f"coordinate {coord_name!r} differs between the batch and a single run")
                break
    if diffs:
        raise _fail("check_batch_equals_one_by_one", case, "; ".join(dict.fromkeys(diffs)))


def check_sample_order_invariant(case: BackendCase) -> None:
    """Permuting the samples permutes the outputs and changes nothing else."""
    assert case.inputs is not None
    n = case.inputs.sizes[SAMPLE]
    order = np.arange(n)[::-1]
    shuffled = case.run(case.inputs.isel({SAMPLE: order}))
    diffs = _differences(shuffled.isel({SAMPLE: np.argsort(order)}), case.run(), case.rtol, case.atol)
    if diffs:
        raise _fail("check_sample_order_invariant", case, "; ".join(diffs))


def check_pickles(case: BackendCase) -> None:
    """The backend survives pickling (process and Dask workers) and still gives the same outputs."""
    try:
        clone = pickle.loads(pickle.dumps(case.backend))
    except Exception as exc:
        raise _fail("check_pickles", case, f"cannot be pickled: {type(exc).__name__}: {exc}") from exc
    diffs = _differences(
        clone.simulate(case.inputs, dict(case.scenario or {})), case.run(), case.rtol, case.atol
    )
    if diffs:
        raise _fail("check_pickles", case, "the unpickled backend gives other outputs: " + "; ".join(diffs))


def _expect_rejection(check: str, case: BackendCase, bad_name: str, call: Callable[[], object]) -> None:
    try:
        call()
    except UserInputError as exc:
        if bad_name not in str(exc):
            raise _fail(check, case, f"the error must name {bad_name!r}, got: {exc}") from exc
        return
    except Exception as exc:
        raise _fail(
            check, case, f"raised {type(exc).__name__} ({exc}); expected a uqmob.errors.UserInputError"
        ) from exc
    raise _fail(check, case, f"{bad_name!r} was accepted silently")


def check_rejects_unknown_parameter(case: BackendCase) -> None:
    """An input variable that is not a declared parameter is rejected with a message naming it."""
    assert case.inputs is not None
    bad = case.inputs.assign({UNKNOWN_PARAMETER: (SAMPLE, np.zeros(case.inputs.sizes[SAMPLE]))})
    _expect_rejection(
        "check_rejects_unknown_parameter",
        case,
        UNKNOWN_PARAMETER,
        lambda: case.backend.simulate(bad, dict(case.scenario or {})),
    )


def check_rejects_unknown_scenario_key(case: BackendCase) -> None:
    """A scenario key the backend does not understand is rejected with a message naming it."""
    scenario = {**dict(case.scenario or {}), UNKNOWN_SCENARIO_KEY: 1}
    inputs = case.inputs
    assert inputs is not None
    _expect_rejection(
        "check_rejects_unknown_scenario_key",
        case,
        UNKNOWN_SCENARIO_KEY,
        lambda: case.backend.simulate(inputs, scenario),
    )


ALL_CHECKS: tuple[Callable[[BackendCase], None], ...] = (
    check_declares_parameters,
    check_output_schema,
    check_output_template,
    check_finite_at_nominal,
    check_deterministic,
    check_inputs_not_mutated,
    check_batch_equals_one_by_one,
    check_sample_order_invariant,
    check_pickles,
    check_rejects_unknown_parameter,
    check_rejects_unknown_scenario_key,
)
