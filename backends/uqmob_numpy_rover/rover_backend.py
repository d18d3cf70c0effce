"""What every rover backend shares: its options, declarations, terrain model, inputs and pickling.

``numpy-rover`` and ``bullet-rover`` run the same rover on the same scenario with the same
uncertain parameters and outputs; only the way the rover moves differs. :class:`RoverBackend`
holds everything that follows from the shared part, so a rover backend says only how it moves:
its own options (validated with :func:`check_number_option`) and ``simulate``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import xarray as xr

from uqmob.backend import BaseBackend, ParameterInfo, nominal_inputs
from uqmob.contract import SAMPLE, is_real_number
from uqmob.errors import UserInputError
from uqmob_numpy_rover.outputs import BODY_OUTPUTS, WHEEL_OUTPUTS, add_waypoint_outputs, rover_dataset
from uqmob_numpy_rover.scenario import SCENARIO_KEYS, RoverScenario, parse_scenario
from uqmob_numpy_rover.simulation import output_times
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED
from uqmob_numpy_rover.step_size import (
    DEFAULT_MIN_STEP_S,
    DEFAULT_STEP_TOLERANCE_M,
    StepChoice,
    StepSizeError,
    StepSizeWarning,
    choose_step,
    start_step,
)
from uqmob_numpy_rover.vehicle import WHEEL_NAMES, Vehicle, vehicle_parameters
from uqmob_terrain.heightmap import HeightmapTerrain
from uqmob_terrain.scenario import file_digest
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
    >>> check_number_option("numpy-rover", "gravity", np.float32(1.0), positive=True)
    1.0
    >>> check_number_option("numpy-rover", "creep_speed", -1.0)
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: numpy-rover option creep_speed = -1.0: must be a finite number >= 0
    """
    if is_real_number(value) and math.isfinite(value):
        number = float(value)
        if number > 0.0 or (number == 0.0 and not positive):
            return number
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
        if _MODE.match(name) and params[name].units == "1":  # a random field's KL mode: any real
            low, low_inc, high, high_inc = -math.inf, False, math.inf, False
        with np.errstate(invalid="ignore"):
            ok = (
                np.isfinite(v)
                & ((v >= low) if low_inc else (v > low))
                & ((v <= high) if high_inc else (v < high))
            )
        if not ok.all():
            out[name] = ~ok
    return out


_MODE = re.compile(r"^.+_mode_[1-9][0-9]*$")
#: Random fields built per (name, table, grid), kept per process: a KL expansion takes up to a second.
_FIELDS: dict[str, Any] = {}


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
    step_tolerance_m : float
        ``dt_s = "auto"`` keeps the longest step at which halving it moves every probe run's final
        position by less than this [m] (default 1 mm); a fixed ``dt_s`` is checked against it.
    min_step_s : float
        The shortest step the search tries [s] (default 0.1 ms); below it the study stops.
    """

    SCENARIO_KEYS = SCENARIO_KEYS
    #: The constructor options, in the order ``repr`` shows them (subclasses add theirs).
    OPTIONS: tuple[str, ...] = (
        "terrain_model", "terrain_options", "damping_ratio", "creep_speed", "gravity", "step_tolerance_m",
        "min_step_s",
    )  # fmt: skip
    #: The longest step ``dt_s = "auto"`` starts from [s] (halved from there).
    AUTO_START_S = 0.02
    #: Attributes holding built terrain models: not pickled, rebuilt on first use from the options.
    LAZY_MODELS: tuple[str, ...] = ("_model",)

    def __init__(
        self,
        terrain_model: str = DEFAULT_TERRAIN_MODEL,
        terrain_options: Mapping[str, Any] | None = None,
        damping_ratio: float = 0.5,
        creep_speed: float = DEFAULT_CREEP_SPEED,
        gravity: float = 9.81,
        step_tolerance_m: float = DEFAULT_STEP_TOLERANCE_M,
        min_step_s: float = DEFAULT_MIN_STEP_S,
    ) -> None:
        self.damping_ratio = check_number_option(self.name, "damping_ratio", damping_ratio)
        self.creep_speed = check_number_option(self.name, "creep_speed", creep_speed)
        self.gravity = check_number_option(self.name, "gravity", gravity, positive=True)
        self.step_tolerance_m = check_number_option(self.name, "step_tolerance_m", step_tolerance_m, True)
        self.min_step_s = check_number_option(self.name, "min_step_s", min_step_s, positive=True)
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
        """Every numeric soil and vehicle field, nominal values from the scenario's soil and vehicle.

        A soil field declared as a random field (``scenario["fields"]``) is replaced by its KL
        modes ``NAME_mode_1 ... _m``: independent standard normals (units ``1``, nominal 0).
        """
        sc = parse_scenario(self.resolve_scenario(scenario))
        params = {**soil_parameters(sc.soil), **vehicle_parameters(sc.vehicle)}
        for name, field in self.random_fields(sc).items():
            params.pop(name, None)
            for mode in field.mode_parameters():
                params[mode.name] = ParameterInfo(mode.name, "1", 0.0, mode.description)
        return params

    def resolve_scenario(self, scenario: Mapping[str, Any] | None) -> dict[str, Any]:
        """The base class's, plus the SHA-256 of each map file in ``terrain`` and ``soil_map``.

        The run cache keys runs on the resolved scenario, so a map file whose content changed
        (even under the same name) never reuses runs made on the old one.
        """
        resolved = super().resolve_scenario(scenario)
        for key in ("terrain", "soil_map"):
            table = resolved.get(key)
            if isinstance(table, Mapping) and "file" in table:
                digest = file_digest(table["file"])
                if digest is not None:
                    resolved[key] = {**table, "sha256": digest}
        return resolved

    # -- terrain maps and random fields -------------------------------------------------------------
    def field_grid(self, scenario: Mapping[str, Any] | None) -> tuple[np.ndarray, np.ndarray]:
        """The grid ``(x, y)`` [m] (increasing) random soil fields are discretised on.

        The heightmap's grid, else the soil map's; a scenario with neither has no map to put a
        field on (a ``UserInputError`` saying so).
        """
        sc = parse_scenario(self.resolve_scenario(scenario))
        return self._field_grid(sc)

    @staticmethod
    def _field_grid(sc: RoverScenario) -> tuple[np.ndarray, np.ndarray]:
        if isinstance(sc.terrain, HeightmapTerrain):
            return sc.terrain.x, sc.terrain.y
        if sc.soil_map is not None:
            return sc.soil_map.x, sc.soil_map.y
        raise UserInputError(
            "a random soil field needs a map to live on: give the scenario a heightmap terrain "
            '(terrain = {type = "heightmap", file = ...}) or a soil_map; on the plane use a scalar '
            "parameter instead"
        )

    def random_fields(self, sc: RoverScenario) -> dict[str, Any]:
        """The scenario's random soil fields, ``{soil field: uqmob.fields.RandomField}`` (built once)."""
        from uqmob.fields import RandomField, parse_field

        if not sc.fields:
            return {}
        x, y = self._field_grid(sc)
        units = {name: info.units for name, info in soil_parameters(sc.soil).items()}
        out = {}
        problems = []
        for name, table in sc.fields.items():
            if name not in SOIL_FIELDS:
                problems.append(
                    f"scenario fields.{name}: only soil fields can be random fields over the map "
                    f"(allowed: {', '.join(SOIL_FIELDS)})"
                )
                continue
            key = json.dumps(
                [name, dict(table), [float(x[0]), float(x[-1]), len(x), float(y[0]), float(y[-1]), len(y)]],
                sort_keys=True,
                default=repr,
            )
            field = _FIELDS.get(key)
            if field is None:
                spec = parse_field(name, table)
                field = RandomField(spec, x, y, units=units.get(name, ""))
                _FIELDS[key] = field
            out[name] = field
        if problems:
            raise UserInputError("; ".join(problems))
        return out

    def map_layers(self, scenario: Mapping[str, Any] | None = None) -> xr.Dataset | None:
        """The scenario's map as layers on one grid, for figures of paths on the map (None on a plane).

        Variables over ``(y, x)`` [m]: ``elevation`` [m] (a heightmap's grid, else the soil map's,
        where the ground is the plane), ``soil_class`` (the nearest class, where a soil map is
        given) and, for each random soil field ``NAME``, ``NAME_example``: one realisation
        (standard normal mode values from seed 0) in the field's units.

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> NumpyRover().map_layers({"slope_deg": 10.0}) is None
        True
        """
        sc = parse_scenario(self.resolve_scenario(scenario))
        if not isinstance(sc.terrain, HeightmapTerrain) and sc.soil_map is None:
            return None
        x, y = self._field_grid(sc)
        gx, gy = np.meshgrid(x, y)  # (y, x)
        units = {name: info.units for name, info in soil_parameters(sc.soil).items()}
        data: dict[str, Any] = {
            "elevation": (("y", "x"), sc.terrain.height(gx, gy), {"units": "m", "long_name": "ground height"})
        }
        if sc.soil_map is not None:
            data["soil_class"] = (
                ("y", "x"), sc.soil_map.class_at(gx, gy),
                {"units": "1", "long_name": "soil class (nearest cell of the soil map)",
                 "class_names": "; ".join(f"{c}: {s.name}" for c, s in sorted(sc.soil_map.table.items()))},
            )  # fmt: skip
        for name, field in self.random_fields(sc).items():
            xi = np.random.default_rng(0).standard_normal((1, len(field.names)))
            data[f"{name}_example"] = (
                ("y", "x"), field.grid_values(xi)[0].T,
                {"units": units.get(name, ""), "long_name": f"one realisation of the {name} field (seed 0)",
                 "description": field.describe()},
            )  # fmt: skip
        coords = {"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})}
        return xr.Dataset(data, coords=coords)

    def field_values(
        self, sc: RoverScenario, values: Mapping[str, Any], n: int
    ) -> dict[str, tuple[Any, np.ndarray]] | None:
        """Each random field with its samples' mode values ``xi`` (n, m), from the inputs' ``values``."""
        fields = self.random_fields(sc)
        if not fields:
            return None
        out = {}
        for name, field in fields.items():
            xi = np.stack(
                [np.broadcast_to(np.asarray(values[m], dtype=np.float64), (n,)) for m in field.names], axis=1
            )
            out[name] = (field, xi)
        return out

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
    #: wheels' secant, the headway stuck rule and the rounded output times (2026-12-13); 3 since
    #: the energy audit and the ``energy`` output (2026-12-21).
    revision = 3
    #: Whether :meth:`simulate` adds ``cross_track_error`` and ``time_to_goal`` when the scenario
    #: has ``waypoints`` (numpy-rover does; a backend that does not follow them yet says False).
    reports_waypoints = False
    #: Batch sizes of :meth:`warm_up`'s runs: each compiles the kernels a batch of that size uses.
    WARM_UP_BATCHES: tuple[int, ...] = (1,)

    def warm_up(
        self,
        scenario: Mapping[str, Any] | None = None,
        inputs: xr.Dataset | None = None,
        simulate_many: Callable[..., list[xr.Dataset]] | None = None,
    ) -> dict[str, Any]:
        """Compile the kernels, then choose (``dt_s = "auto"``) or check the step; the step to run with.

        The runner calls it once before the first batch, outside the method times. The step search
        (:meth:`step_choice`) runs the probe ``inputs`` (default: the nominal inputs) at the start
        step and its halves. A fixed ``dt_s`` that has not converged gets a
        :class:`~uqmob_numpy_rover.step_size.StepSizeWarning`. A scenario this backend would
        reject is left for the real run to report.

        Parameters
        ----------
        scenario : mapping, optional
            The study's scenario.
        inputs : xarray.Dataset, optional
            Probe inputs (dim ``sample``, one variable per uncertain parameter): the nominal values
            and the extremes of the study's ranges.
        simulate_many : callable, optional
            The runner's ``uqmob.design_runs.SimulateOnExecutor``: the step search's probe runs
            go to the study's executor, the start step and its half side by side (bullet-rover
            runs them one sample at a time, so two workers halve the search); without it they
            run here. Either way the same runs, so the same step.

        Returns
        -------
        dict
            ``{"dt_s": step}``: the scenario value every batch should run with (so that worker
            processes, whose backends never ran this search, use the same step); empty when the
            scenario is invalid. :meth:`step_choice` gives the details.

        Raises
        ------
        StepSizeError
            When ``dt_s = "auto"`` found no converged step down to ``min_step_s``.

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> NumpyRover().warm_up({"soil": "toyoura-sand", "duration_s": 2.0})
        {'dt_s': 0.02}
        """
        try:
            sc = parse_scenario(self.resolve_scenario(scenario))
        except UserInputError:
            return {}
        one_step = {**(scenario or {}), "duration_s": sc.dt_s, "output_interval_s": sc.dt_s, "dt_s": sc.dt_s}
        for n in self.WARM_UP_BATCHES:
            self.simulate(nominal_inputs(self, n, one_step), one_step)
        choice = self.step_choice(scenario, inputs, simulate_many)
        if not choice.converged:
            warnings.warn(StepSizeWarning(choice.describe(self.name)), stacklevel=2)
        return {"dt_s": choice.dt_s}

    def step_choice(
        self,
        scenario: Mapping[str, Any] | None = None,
        inputs: xr.Dataset | None = None,
        simulate_many: Callable[..., list[xr.Dataset]] | None = None,
    ) -> StepChoice:
        """The step ``scenario`` runs with and how it was found (searched once and kept, per process).

        With ``dt_s = "auto"``: the longest step from :attr:`AUTO_START_S` (fitted to the output
        interval) down, halving, at which halving moves every probe run's final position by less
        than ``step_tolerance_m`` and changes no probe's status between ok and failed
        (:func:`~uqmob_numpy_rover.step_size.choose_step`). With a fixed ``dt_s``: that step checked
        against half of it (for bullet-rover, its Bullet step). ``inputs`` are the probe runs
        (default: the nominal inputs); a call with inputs replaces what an earlier one found.
        ``simulate_many`` (see :meth:`warm_up`) runs the probes elsewhere, the first two steps at once.

        Raises
        ------
        StepSizeError
            When ``dt_s = "auto"`` and no step down to ``min_step_s`` converged.

        Examples
        --------
        >>> from uqmob_numpy_rover.backend import NumpyRover
        >>> choice = NumpyRover().step_choice({"duration_s": 2.0})
        >>> choice.dt_s, choice.steps, choice.converged
        (0.02, (0.02, 0.01), True)
        """
        resolved = self.resolve_scenario(scenario)
        sc = parse_scenario(resolved)
        # Shared by every instance with these options in this process: the runner's warmed-up
        # backend and the one that runs the batches are two instances.
        key = _scenario_key({"backend": self.name, "options": self.effective_options(), "scenario": resolved})
        known = _STEP_CHOICES.get(key)
        if known is None or inputs is not None:
            probes = inputs if inputs is not None else nominal_inputs(self, 1, resolved)
            self.check_inputs(probes, resolved)

            def run_all(steps: Sequence[float]) -> list[tuple[np.ndarray, Sequence[str]]]:
                requests = [(probes, {**resolved, "dt_s": dt}) for dt in steps]
                outs = simulate_many(requests) if simulate_many else [self.simulate(*r) for r in requests]
                finals: list[tuple[np.ndarray, Sequence[str]]] = []
                for out in (o.isel(time=-1) for o in outs):
                    final = np.stack([out[name].values for name in ("x", "y", "z")], axis=-1)
                    finals.append(
                        (np.asarray(final, dtype=np.float64), [str(v) for v in out["status"].values])
                    )
                return finals

            if sc.dt_auto:
                start = start_step(self.auto_start_step(), sc.output_interval_s)
            else:
                start = self.integration_step(sc)
            # the search always runs the start step and its half: both at once (on two workers)
            ahead = dict(zip((start, start / 2.0), run_all([start, start / 2.0]), strict=True))

            def run(dt: float) -> tuple[np.ndarray, Sequence[str]]:
                return ahead.pop(dt) if dt in ahead else run_all([dt])[0]

            try:
                known = choose_step(run, start, self.step_tolerance_m, self.min_step_s, sc.dt_auto, self.name)
            except StepSizeError as exc:
                known = exc
            if isinstance(known, StepChoice) and not sc.dt_auto:
                known = dataclasses.replace(known, dt_s=sc.dt_s)
            _STEP_CHOICES[key] = known
        if isinstance(known, StepSizeError):
            raise StepSizeError(str(known))
        return known

    def auto_start_step(self) -> float:
        """The longest step ``dt_s = "auto"`` tries [s] (:attr:`AUTO_START_S`)."""
        return self.AUTO_START_S

    def integration_step(self, sc: RoverScenario) -> float:
        """The step the dynamics really take for a fixed ``sc.dt_s`` [s] (here ``dt_s`` itself)."""
        return sc.dt_s

    def scenario_to_run(self, scenario: Mapping[str, Any] | None) -> tuple[dict[str, Any], RoverScenario]:
        """The resolved scenario with ``dt_s = "auto"`` replaced by the chosen step, and its parse."""
        resolved = self.resolve_scenario(scenario)
        sc = parse_scenario(resolved)
        if sc.dt_auto:
            resolved = {**resolved, "dt_s": self.step_choice(resolved).dt_s}
            sc = parse_scenario(resolved)
        return resolved, sc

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
        out = rover_dataset(
            np.arange(0),
            output_times(n_out, sc.output_every, sc.dt_s),
            {name: np.empty((0, n_out)) for name in BODY_OUTPUTS},
            {name: np.empty((0, n_out, len(WHEEL_NAMES))) for name in WHEEL_OUTPUTS},
            [],
        )
        if sc.waypoints is not None and self.reports_waypoints:  # how well a run followed them
            out = add_waypoint_outputs(out, None)
        return out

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


#: The steps :meth:`RoverBackend.step_choice` found (or its error), by backend, options and scenario.
_STEP_CHOICES: dict[str, StepChoice | StepSizeError] = {}


def _scenario_key(resolved: Mapping[str, Any]) -> str:
    """A resolved scenario as canonical JSON (arrays as lists), to remember a step choice by."""
    return json.dumps(dict(resolved), sort_keys=True, default=lambda value: np.asarray(value).tolist())
