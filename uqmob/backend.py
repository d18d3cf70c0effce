"""The Backend protocol: what a simulator must offer to be driven by uqmob.

A backend

- declares the uncertain parameters it accepts (:class:`ParameterInfo`) and the scenario keys it
  understands (:class:`ScenarioKey`);
- simulates a batch with ``simulate(inputs, scenario)``: ``inputs`` is an :class:`xarray.Dataset`
  with dim ``sample`` and one variable per parameter in physical units (parameters left out keep
  their nominal value), ``scenario`` the mapping from the study file. It returns a Dataset with dim
  ``sample`` plus any others, and optionally a per-sample ``status`` variable;
- is constructed from the options in the study's ``[backend]`` table: ``Backend(**options)``;
- may offer ``effective_options() -> dict``: the options it really uses, its own internal
  defaults merged in. The run cache keys runs on them (else on the constructor's arguments with the
  signature's defaults), so a changed internal default is never served runs made under the old one.
- may declare ``preferred_batch_size: int``, the runs per batch it works best with: a vectorised
  backend whose cost per batch hardly grows with its size wants large ones. The runner then cuts each
  method's runs into batches of at most that size, as equal as possible (else about 8 batches of 32 to
  64 runs); ``--batch-size`` still overrides both.
- may offer ``output_template(scenario) -> Dataset``: what ``simulate`` returns, without samples
  (every variable with its dims and units, the coordinates of the other dims). ``uqmob validate``
  then checks ``[analysis].outputs`` and ``.wheel`` against it before anything runs (else only
  once the first batch is back), and the conformance check ``check_output_template`` holds the
  declaration to what ``simulate`` really returns.
- may declare ``revision``: a string or number to change whenever the same inputs give other
  outputs (a fixed bug, a changed output grid) while the package version stays the same (a
  development version). It enters the run cache's key, so such runs are never mixed with older ones.
- may offer ``code_identity() -> list[str]``: the identity of code it runs besides its own
  package (a plugged-in terrain model: :func:`uqmob.identity.code_identity` of its class gives its
  distribution, version, source hash when installed from a local directory, and ``revision``).
  The strings enter the run cache's key next to the backend's own identity
  (:func:`uqmob.registry.backend_identity`), so an edited plugin is never served old runs.
- declares each parameter's valid range in its :class:`ParameterInfo` (``lower``, ``upper``):
  ``uqmob validate`` refuses a distribution that puts more than 0.1 % of its probability outside
  it (:mod:`uqmob.study.bounds`).
- may offer ``warm_up(scenario)``: a cheap call that gets the backend ready (a compiled backend
  compiles its kernels, which can take a minute on first use). The runner calls it once, before
  the first batch it has to run and outside every method's timing, so that the first method's
  time (the paper's Table III) is not the compiler's. It may return a mapping of scenario values
  it chose (a rover's ``{"dt_s": step}`` for ``dt_s = "auto"``): the runner sends them with every
  batch, so worker processes run with the choice instead of making it again each. It may accept
  the keywords ``inputs`` (probe inputs: each parameter's centre and its 0.1 % and 99.9 %
  quantiles, :func:`uqmob.design_runs.probe_inputs`) and ``simulate_many`` (a callable that runs
  a list of ``(inputs, scenario)`` on the study's executor, all at once, and returns what
  ``simulate`` would, in order: :class:`uqmob.design_runs.SimulateOnExecutor`); the runner passes
  each only to a ``warm_up`` whose signature names it. The executor's workers start and build the
  backend meanwhile.
- may offer ``map_layers(scenario)``: the map the scenario drives on as an ``xarray.Dataset``
  (see :mod:`uqmob.report.map_figure`), stored with the study for the report's map figure.

Subclass :class:`BaseBackend` for the checks every backend needs, or wrap a plain one-sample
function with :func:`function_backend`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, STATUS, is_real_number, is_snake_case
from uqmob.errors import ParameterError, ScenarioError, unknown_name_message


def _all_numbers(values: np.ndarray) -> bool:
    """Whether an object array holds only real numbers (e.g. floats a pandas column kept as objects)."""
    return values.dtype == object and all(is_real_number(v) for v in values.tolist())


@dataclass(frozen=True)
class ParameterInfo:
    """An input a backend accepts as uncertain, with the range of values it can run.

    Parameters
    ----------
    name, units, description : str
        The parameter's snake_case name, its units and a one-line meaning.
    nominal : float
        The value used when a study leaves the parameter out.
    lower, upper : float or None
        The valid range's bounds (``None``: unbounded on that side). ``uqmob validate`` reports
        the probability mass a study's distribution puts outside them.
    lower_inclusive, upper_inclusive : bool
        Whether the bound itself is a valid value (``cohesion >= 0`` but ``friction_angle < 90``).

    Examples
    --------
    >>> ParameterInfo("cohesion", "Pa", 800.0, "soil cohesion c").units
    'Pa'
    >>> phi = ParameterInfo("friction_angle", "deg", 38.0, "phi", 0.0, 90.0, upper_inclusive=False)
    >>> phi.range_text(), phi.contains(90.0), phi.contains(0.0)
    ('[0, 90)', False, True)
    """

    name: str
    units: str
    nominal: float
    description: str
    lower: float | None = None
    upper: float | None = None
    lower_inclusive: bool = True
    upper_inclusive: bool = True

    @property
    def bounded(self) -> bool:
        """Whether the parameter declares a finite bound on either side."""
        return _finite_bound(self.lower) is not None or _finite_bound(self.upper) is not None

    def contains(self, value: float) -> bool:
        """Whether ``value`` is a finite number inside the declared range."""
        x = float(value)
        if not math.isfinite(x):
            return False
        low, high = _finite_bound(self.lower), _finite_bound(self.upper)
        if low is not None and (x < low or (x == low and not self.lower_inclusive)):
            return False
        return not (high is not None and (x > high or (x == high and not self.upper_inclusive)))

    def range_text(self) -> str:
        """The range in interval notation, e.g. ``[0, inf)``."""
        low, high = _finite_bound(self.lower), _finite_bound(self.upper)
        left = "(-inf" if low is None else ("[" if self.lower_inclusive else "(") + f"{low:g}"
        right = "inf)" if high is None else f"{high:g}" + ("]" if self.upper_inclusive else ")")
        return f"{left}, {right}"


def _finite_bound(bound: float | None) -> float | None:
    """A bound as a float, ``None`` for no bound (an infinite bound is no bound)."""
    return None if bound is None or not math.isfinite(float(bound)) else float(bound)


@dataclass(frozen=True)
class ScenarioKey:
    """A key of the study's ``[scenario]`` table that a backend understands."""

    name: str
    description: str
    default: Any = None


@dataclass(frozen=True)
class OutputInfo:
    """An output of a :func:`function_backend`: units and the dims of one sample's value."""

    units: str
    dims: tuple[str, ...] = ()
    long_name: str = ""


@runtime_checkable
class Backend(Protocol):
    """What uqmob needs from a simulator. See the module docstring."""

    name: ClassVar[str]
    description: ClassVar[str]

    def parameters(self, scenario: Mapping[str, Any] | None = None) -> Mapping[str, ParameterInfo]:
        """The uncertain parameters accepted; nominal values may depend on the scenario."""
        ...

    def scenario_keys(self) -> Mapping[str, ScenarioKey]:
        """The scenario keys understood."""
        ...

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        """Run every sample of ``inputs`` under ``scenario``."""
        ...


class BaseBackend(ABC):
    """Convenience base class: input and scenario checks shared by all backends.

    Subclasses set ``name``, ``description``, ``PARAMETERS`` (or override :meth:`parameters`),
    ``SCENARIO_KEYS`` and implement :meth:`simulate`, calling :meth:`check_inputs` and
    :meth:`resolve_scenario` first. ``__init__`` takes the ``[backend]`` options.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    PARAMETERS: ClassVar[Sequence[ParameterInfo]] = ()
    SCENARIO_KEYS: ClassVar[Sequence[ScenarioKey]] = ()

    def parameters(self, scenario: Mapping[str, Any] | None = None) -> Mapping[str, ParameterInfo]:
        return {p.name: p for p in self.PARAMETERS}

    def scenario_keys(self) -> Mapping[str, ScenarioKey]:
        return {k.name: k for k in self.SCENARIO_KEYS}

    @abstractmethod
    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        """Run every sample of ``inputs`` under ``scenario`` (see the module docstring)."""

    def example_scenario(self) -> dict[str, Any]:
        """A cheap, valid scenario for the conformance checks (override for slow models)."""
        return {}

    # -- checks shared by every backend -------------------------------------------------------
    def resolve_scenario(self, scenario: Mapping[str, Any] | None) -> dict[str, Any]:
        """Reject unknown keys (naming them, with a did-you-mean) and fill in defaults."""
        keys = self.scenario_keys()
        scenario = dict(scenario or {})
        for key in scenario:
            if key not in keys:
                raise ScenarioError(f"{self.name}: " + unknown_name_message("scenario key", key, keys))
        return {name: scenario.get(name, k.default) for name, k in keys.items()}

    def check_inputs(self, inputs: xr.Dataset, scenario: Mapping[str, Any] | None = None) -> None:
        """Reject unknown parameters and inputs without a ``sample`` dim."""
        if not isinstance(inputs, xr.Dataset):
            raise ParameterError(
                f"{self.name}: inputs must be an xarray.Dataset, got {type(inputs).__name__}"
            )
        known = self.parameters(scenario)
        for name in inputs.data_vars:
            if name not in known:
                raise ParameterError(f"{self.name}: " + unknown_name_message("parameter", str(name), known))
            if inputs[name].dims != (SAMPLE,):
                raise ParameterError(
                    f"{self.name}: parameter {name!r} must have dims ('sample',), got {inputs[name].dims}"
                )
            if not np.issubdtype(inputs[name].dtype, np.number) and not _all_numbers(inputs[name].values):
                first = inputs[name].values.tolist()[0] if inputs.sizes[SAMPLE] else None
                raise ParameterError(
                    f"{self.name}: parameter {name!r} must hold numbers, got dtype "
                    f"{inputs[name].dtype} (first value {first!r})"
                )

    def parameter_values(
        self, inputs: xr.Dataset, scenario: Mapping[str, Any] | None = None
    ) -> dict[str, np.ndarray]:
        """Every declared parameter as a float array over samples; missing ones at nominal."""
        n = inputs.sizes.get(SAMPLE, 0)
        return {
            name: (
                np.asarray(inputs[name].values, dtype=float)
                if name in inputs
                else np.full(n, float(info.nominal))
            )
            for name, info in self.parameters(scenario).items()
        }

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def nominal_inputs(backend: Backend, n: int = 1, scenario: Mapping[str, Any] | None = None) -> xr.Dataset:
    """A Dataset of ``n`` samples, every parameter at its nominal value.

    Examples
    --------
    >>> from uqmob_analytic.ishigami import Ishigami
    >>> nominal_inputs(Ishigami(), 2).sizes["sample"]
    2
    """
    params = backend.parameters(scenario)
    return xr.Dataset(
        {name: (SAMPLE, np.full(n, float(p.nominal)), {"units": p.units}) for name, p in params.items()},
        coords={SAMPLE: np.arange(n)},
    )


@dataclass
class _FunctionSpec:
    function: Callable[..., Mapping[str, Any]]
    parameters: tuple[ParameterInfo, ...]
    outputs: dict[str, OutputInfo]
    scenario_keys: tuple[ScenarioKey, ...] = ()
    coords: dict[str, Any] = field(default_factory=dict)


class FunctionBackend(BaseBackend):
    """A backend made from a plain one-sample function by :func:`function_backend`.

    The function is called as ``f(params, scenario)`` with ``params`` a dict of floats; it
    returns a mapping from output name to a scalar or an array whose shape matches the output's
    declared dims. An exception or a non-finite value marks that sample as failed in ``status``
    (``"<ExceptionType>: <message>"`` or ``"non-finite output"``); when every sample of a batch
    raises, the result holds ``status`` alone.
    """

    _spec: ClassVar[_FunctionSpec]

    def parameters(self, scenario: Mapping[str, Any] | None = None) -> Mapping[str, ParameterInfo]:
        return {p.name: p for p in self._spec.parameters}

    def scenario_keys(self) -> Mapping[str, ScenarioKey]:
        return {k.name: k for k in self._spec.scenario_keys}

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        resolved = self.resolve_scenario(scenario)
        values = self.parameter_values(inputs, resolved)
        n = inputs.sizes[SAMPLE]
        outputs = self._spec.outputs
        results: dict[str, list[np.ndarray]] = {name: [] for name in outputs}
        status: list[str] = []
        for i in range(n):
            params = {name: float(v[i]) for name, v in values.items()}
            try:
                out = self._spec.function(params, resolved)
                row = {name: np.asarray(out[name], dtype=float) for name in outputs}
                for name, arr in row.items():
                    if arr.ndim != len(outputs[name].dims):
                        raise ValueError(
                            f"output {name!r} has {arr.ndim} dims, declared {outputs[name].dims}"
                        )
                finite = all(np.all(np.isfinite(arr)) for arr in row.values())
                status.append("ok" if finite else "non-finite output")
            except Exception as exc:  # a failed run is data, not a crash of the whole batch
                row = {name: None for name in outputs}  # type: ignore[misc]
                status.append(f"{type(exc).__name__}: {exc}")
            for name in outputs:
                results[name].append(row[name])  # type: ignore[arg-type]
        sample_coord = {SAMPLE: inputs[SAMPLE].values if SAMPLE in inputs.coords else np.arange(n)}
        if all(reason != "ok" and reason != "non-finite output" for reason in status):
            # no sample gave outputs, so the length of their dims is unknown: return the failure
            # reasons alone (the runner gives these samples NaN outputs shaped like other batches')
            return xr.Dataset({STATUS: (SAMPLE, np.array(status, dtype=object))}, coords=sample_coord)
        data_vars: dict[str, Any] = {}
        for name, info in outputs.items():
            shape = next(r for r in results[name] if r is not None).shape
            stacked = np.stack([np.full(shape, np.nan) if r is None else r for r in results[name]])
            attrs = {"units": info.units, "long_name": info.long_name or name.replace("_", " ")}
            data_vars[name] = ((SAMPLE, *info.dims), stacked, attrs)
        data_vars[STATUS] = (SAMPLE, np.array(status, dtype=object))
        coords = {**sample_coord, **self._spec.coords}
        return xr.Dataset(data_vars, coords=coords)


def function_backend(
    name: str,
    parameters: Sequence[ParameterInfo],
    outputs: Mapping[str, OutputInfo],
    *,
    description: str = "",
    scenario_keys: Sequence[ScenarioKey] = (),
    coords: Mapping[str, Any] | None = None,
) -> Callable[[Callable[..., Mapping[str, Any]]], type[FunctionBackend]]:
    """Turn a plain one-sample function into a backend class.

    The decorated name becomes the backend class (it pickles by reference like any class), so
    a simple model is a few lines.

    Examples
    --------
    >>> import numpy as np
    >>> @function_backend(
    ...     "parabola",
    ...     [ParameterInfo("a", "m", 1.0, "curvature")],
    ...     {"y": OutputInfo("m")},
    ... )
    ... def Parabola(params, scenario):
    ...     return {"y": params["a"] ** 2}
    >>> import xarray as xr
    >>> ds = Parabola().simulate(xr.Dataset({"a": ("sample", [2.0, 3.0])}), {})
    >>> ds["y"].values.tolist()
    [4.0, 9.0]
    """
    for p in parameters:
        if not is_snake_case(p.name) or not math.isfinite(p.nominal):
            raise ParameterError(f"{name}: parameter {p.name!r} needs a snake_case name and a finite nominal")

    def decorate(function: Callable[..., Mapping[str, Any]]) -> type[FunctionBackend]:
        spec = _FunctionSpec(
            function=function,
            parameters=tuple(parameters),
            outputs=dict(outputs),
            scenario_keys=tuple(scenario_keys),
            coords=dict(coords or {}),
        )
        cls = type(
            function.__name__,
            (FunctionBackend,),
            {
                "name": name,
                "description": description or (function.__doc__ or "").strip().split("\n")[0],
                "_spec": spec,
                "__module__": function.__module__,
                "__qualname__": function.__qualname__,
                "__doc__": function.__doc__,
            },
        )
        return cls

    return decorate
