"""What every rover backend shares: its options, declarations, terrain model, inputs and pickling.

``numpy-rover`` and ``bullet-rover`` run the same rover on the same scenario with the same
uncertain parameters and outputs; only the way the rover moves differs. :class:`RoverBackend`
holds everything that follows from the shared part, so a rover backend says only how it moves:
its own options (validated with :func:`check_number_option`) and ``simulate``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
import xarray as xr

from uqmob.backend import BaseBackend, ParameterInfo, nominal_inputs
from uqmob.contract import SAMPLE
from uqmob.errors import UserInputError
from uqmob_numpy_rover.outputs import BODY_OUTPUTS, WHEEL_OUTPUTS, rover_dataset
from uqmob_numpy_rover.scenario import SCENARIO_KEYS, RoverScenario, parse_scenario
from uqmob_numpy_rover.simulation import output_times
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED
from uqmob_numpy_rover.vehicle import WHEEL_NAMES, Vehicle, vehicle_parameters
from uqmob_terramechanics.protocol import TerrainModel
from uqmob_terramechanics.registry import DEFAULT_TERRAIN_MODEL, get_terrain_model_class, load_terrain_model
from uqmob_terramechanics.soil import NUMERIC_FIELDS as SOIL_FIELDS
from uqmob_terramechanics.soil import Soil, soil_parameters

#: Options the rover passes to a terrain model unless the user sets them. The Ishigami model's
#: bulldozing force jumps with sign(slip angle); a ramp over 1 deg keeps a straight run on flat ground
#: exactly symmetric instead of chattering on round-off (no effect at the 10-40 deg of a side slope).
#: Six graded Gauss-Legendre nodes per side instead of the model's eight: the wheel forces change by
#: at most 4e-7 of the largest component on the paper soils (1e-5 at a sinkage exponent of 0.3), a
#: 60 s traverse's final position by under 0.001 mm (the step-size error is about 1 mm), and a step
#: costs a fifth less (docs/rover.md).
DEFAULT_TERRAIN_OPTIONS: dict[str, dict[str, Any]] = {
    "ishigami-wheel": {"bulldozing_ramp": math.radians(1.0), "nodes": 6}
}


def check_number_option(backend: str, option: str, value: object, positive: bool = False) -> float:
    """``value`` as a float if it is a finite real number ``>= 0`` (``> 0`` if ``positive``).

    Examples
    --------
    >>> check_number_option("numpy-rover", "gravity", 9.81, positive=True)
    9.81
    >>> check_number_option("numpy-rover", "creep_speed", -1.0)
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: numpy-rover option creep_speed = -1.0: must be a finite number >= 0
    """
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        if value > 0.0 or (value == 0.0 and not positive):
            return float(value)
    allowed = "a positive number" if positive else "a finite number >= 0"
    raise UserInputError(f"{backend} option {option} = {value!r}: must be {allowed}")


#: (lower, lower inclusive, upper, upper inclusive) of the values a sample may take, per parameter;
#: every other parameter must be positive (see :func:`invalid_samples`).
VALID_RANGES: dict[str, tuple[float, bool, float, bool]] = {
    "cohesion": (0.0, True, math.inf, False),
    "friction_angle": (0.0, True, 90.0, False),
    "k_c": (0.0, True, math.inf, False),
    "k_phi": (0.0, True, math.inf, False),
}


def invalid_samples(
    values: Mapping[str, np.ndarray], params: Mapping[str, ParameterInfo]
) -> dict[str, np.ndarray]:
    """Per parameter, which samples hold a value the rover cannot run (non-finite or out of range).

    Parameters
    ----------
    values : mapping
        Every name of ``params`` to its per-sample values, shape (n,).
    params : mapping
        The backend's parameters (:meth:`RoverBackend.parameters`).

    Returns
    -------
    dict
        Only the parameters with at least one bad sample, each to a boolean mask (n,).
        :data:`VALID_RANGES` gives the allowed ranges; any other parameter must be positive.

    Examples
    --------
    >>> from uqmob_numpy_rover.backend import NumpyRover
    >>> params = NumpyRover().parameters()
    >>> values = {k: np.array([p.nominal, p.nominal]) for k, p in params.items()}
    >>> values["cohesion"] = np.array([0.0, -5.0])
    >>> values["body_mass"] = np.array([np.nan, 12.0])
    >>> {k: v.tolist() for k, v in invalid_samples(values, params).items()}
    {'cohesion': [False, True], 'body_mass': [True, False]}
    """
    out = {}
    for name in params:
        v = values[name]
        low, low_inc, high, high_inc = VALID_RANGES.get(name, (0.0, False, math.inf, False))
        with np.errstate(invalid="ignore"):
            ok = (
                np.isfinite(v)
                & ((v >= low) if low_inc else (v > low))
                & ((v <= high) if high_inc else (v < high))
            )
        if not ok.all():
            out[name] = ~ok
    return out


def invalid_input_reasons(values: Mapping[str, np.ndarray], params: Mapping[str, ParameterInfo]) -> list[str]:
    """Per sample, why its inputs cannot run (``"invalid input: cohesion = -5"``), or ``""``.

    Examples
    --------
    >>> from uqmob_numpy_rover.backend import NumpyRover
    >>> params = NumpyRover().parameters()
    >>> values = {k: np.array([p.nominal, p.nominal]) for k, p in params.items()}
    >>> values["cohesion"] = np.array([8000.0, -5.0])
    >>> invalid_input_reasons(values, params)
    ['', 'invalid input: cohesion = -5']
    """
    invalid = invalid_samples(values, params)
    n = len(next(iter(values.values())))
    return [
        "invalid input: " + ", ".join(f"{k} = {values[k][i]:g}" for k, bad in invalid.items() if bad[i])
        if any(bad[i] for bad in invalid.values())
        else ""
        for i in range(n)
    ]


def check_table_option(backend: str, option: str, value: object) -> dict[str, Any]:
    """``value`` as a dict if it is a mapping (a TOML table) or None (no options).

    Examples
    --------
    >>> check_table_option("numpy-rover", "terrain_options", None)
    {}
    >>> check_table_option("numpy-rover", "terrain_options", 3)
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: numpy-rover option terrain_options = 3: must be a table of options
    """
    if value is None:
        return {}
    if isinstance(value, Mapping):
        return dict(value)
    raise UserInputError(f"{backend} option {option} = {value!r}: must be a table of options")


class RoverBackend(BaseBackend):
    """The shared part of the rover backends (abstract: subclasses implement ``simulate``).

    Parameters
    ----------
    terrain_model : str
        Name of the wheel-soil model in the ``uqmob.terrain_models`` registry.
    terrain_options : mapping, optional
        Options of that model (merged over :data:`DEFAULT_TERRAIN_OPTIONS`).
    damping_ratio : float
        Damping ratio of the vertical soil damper (default 0.5).
    creep_speed : float
        Speed [m/s] below which horizontal wheel forces fade out (default 1 mm/s).
    gravity : float
        [m/s^2], default 9.81 (the paper's experiments ran on Earth).
    """

    SCENARIO_KEYS = SCENARIO_KEYS
    #: The constructor options, in the order ``repr`` shows them (subclasses add theirs).
    OPTIONS: tuple[str, ...] = ("terrain_model", "terrain_options", "damping_ratio", "creep_speed", "gravity")
    #: Attributes holding built terrain models: not pickled, rebuilt on first use from the options.
    LAZY_MODELS: tuple[str, ...] = ("_model",)

    def __init__(
        self,
        terrain_model: str = DEFAULT_TERRAIN_MODEL,
        terrain_options: Mapping[str, Any] | None = None,
        damping_ratio: float = 0.5,
        creep_speed: float = DEFAULT_CREEP_SPEED,
        gravity: float = 9.81,
    ) -> None:
        self.damping_ratio = check_number_option(self.name, "damping_ratio", damping_ratio)
        self.creep_speed = check_number_option(self.name, "creep_speed", creep_speed)
        self.gravity = check_number_option(self.name, "gravity", gravity, positive=True)
        try:
            get_terrain_model_class(str(terrain_model))
        except UserInputError as exc:
            raise UserInputError(f"{self.name} option terrain_model = {terrain_model!r}: {exc}") from exc
        self.terrain_model = str(terrain_model)
        self.terrain_options = {
            **DEFAULT_TERRAIN_OPTIONS.get(self.terrain_model, {}),
            **check_table_option(self.name, "terrain_options", terrain_options),
        }
        # Built now, so that a bad option fails when the study is validated, not when it runs.
        self._model: TerrainModel | None = self.build_model("terrain_options", self.terrain_options)

    def build_model(self, option: str, options: Mapping[str, Any]) -> TerrainModel:
        """The terrain model with ``options``; a problem with them names the backend's ``option``."""
        try:
            return load_terrain_model(self.terrain_model, **options)
        except UserInputError as exc:
            raise UserInputError(f"{self.name} option {option}: {exc}") from exc

    # -- declarations ---------------------------------------------------------------------------
    def parameters(self, scenario: Mapping[str, Any] | None = None) -> Mapping[str, ParameterInfo]:
        """Every numeric soil and vehicle field, nominal values from the scenario's soil and vehicle."""
        sc = parse_scenario(self.resolve_scenario(scenario))
        return {**soil_parameters(sc.soil), **vehicle_parameters(sc.vehicle)}

    @property
    def model(self) -> TerrainModel:
        """The terrain model (built with the backend, rebuilt on first use after unpickling)."""
        if self._model is None:
            self._model = self.build_model("terrain_options", self.terrain_options)
        return self._model

    # -- the pieces of a run --------------------------------------------------------------------
    @staticmethod
    def sample_soil_and_vehicle(sc: RoverScenario, values: Mapping[str, Any]) -> tuple[Soil, Vehicle]:
        """The scenario's soil and vehicle with the uncertain fields set to ``values``.

        ``values`` maps parameter names to numbers or per-sample arrays; names that are neither a
        soil nor a vehicle field are ignored.
        """
        soil = sc.soil.replace(**{k: values[k] for k in SOIL_FIELDS if k in values})
        vehicle = sc.vehicle.replace(**{k: values[k] for k in vehicle_parameters() if k in values})
        return soil, vehicle

    @staticmethod
    def sample_coordinates(inputs: xr.Dataset) -> npt.NDArray[Any]:
        """The inputs' ``sample`` coordinate, or 0..n-1 when they have none."""
        if SAMPLE in inputs.coords:
            return np.asarray(inputs[SAMPLE].values)
        return np.arange(inputs.sizes[SAMPLE])

    #: The model's revision for the run cache (see :mod:`uqmob.backend`): 2 since the stopped
    #: wheels' secant, the headway stuck rule and the rounded output times (2026-12-13).
    revision = 2
    #: Batch sizes of :meth:`warm_up`'s runs: each compiles the kernels a batch of that size uses.
    WARM_UP_BATCHES: tuple[int, ...] = (1,)

    def warm_up(self, scenario: Mapping[str, Any] | None = None) -> None:
        """Run one step of the scenario so that numba's kernels are compiled before any timing.

        numba compiles them on first use (about a minute after installing) and caches them on
        disk, so worker processes started later load them instead. A scenario this backend would
        reject is left for the real run to report.

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> NumpyRover().warm_up({"soil": "toyoura-sand"})
        """
        try:
            dt = parse_scenario(self.resolve_scenario(scenario)).dt_s
        except UserInputError:
            return
        one_step = {**(scenario or {}), "duration_s": dt, "output_interval_s": dt}
        for n in self.WARM_UP_BATCHES:
            self.simulate(nominal_inputs(self, n, one_step), one_step)

    def scenario_choices(self) -> dict[str, tuple[str, ...]]:
        """The scenario keys with a finite set of named values: the soil presets (``uqmob backends
        NAME`` lists the nominal parameter values for each).

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> NumpyRover().scenario_choices()
        {'soil': ('lunar-simulant', 'toyoura-sand')}
        """
        from uqmob_terramechanics.soil import SOIL_PRESETS

        return {"soil": tuple(SOIL_PRESETS)}

    def output_template(self, scenario: Mapping[str, Any] | None = None) -> xr.Dataset:
        """What :meth:`simulate` returns under ``scenario``, without samples (the names, dims, units).

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> out = NumpyRover().output_template({"duration_s": 2.0})
        >>> dict(out.sizes), out["wheel"].values.tolist()[:2], out["fz"].attrs["units"]
        ({'sample': 0, 'time': 5, 'wheel': 4}, ['front_left', 'front_right'], 'N')
        """
        sc = parse_scenario(self.resolve_scenario(scenario))
        n_out = sc.n_outputs
        return rover_dataset(
            np.arange(0),
            output_times(n_out, sc.output_every, sc.dt_s),
            {name: np.empty((0, n_out)) for name in BODY_OUTPUTS},
            {name: np.empty((0, n_out, len(WHEEL_NAMES))) for name in WHEEL_OUTPUTS},
            [],
        )

    def effective_options(self) -> dict[str, Any]:
        """The options in use, defaults merged in (the run cache keys runs on them).

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> NumpyRover().effective_options()["terrain_options"]["nodes"]
        6
        """
        return {name: getattr(self, name) for name in self.OPTIONS}

    def code_identity(self) -> list[str]:
        """The terrain model's code (distribution, version, source hash, revision) for the run cache.

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> NumpyRover().code_identity()[0].startswith("terrain model ishigami-wheel: uqmob ")
        True
        """
        from uqmob.identity import code_identity

        return [f"terrain model {self.terrain_model}: {code_identity(type(self.model))}"]

    # -- pickling and display -------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        for name in self.LAZY_MODELS:  # rebuilt from the name and options after unpickling
            state[name] = None
        return state

    def __repr__(self) -> str:
        options = ", ".join(f"{name}={getattr(self, name)!r}" for name in self.OPTIONS)
        return f"{type(self).__name__}({options})"
