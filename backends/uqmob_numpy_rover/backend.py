"""The ``numpy-rover`` backend: the paper's four-wheeled rover, all samples of a batch in one run.

Every sample of a batch advances in the same array operations (sample x wheel x ...), so a
500-sample Monte Carlo is one simulation. The wheel-soil model is a plug-in, found by name in the
``uqmob.terrain_models`` registry. See ``docs/rover.md`` for the model, frames and integrator.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, is_real_number
from uqmob.errors import UserInputError, did_you_mean
from uqmob_numpy_rover.kernels import PARALLEL_MIN_SAMPLES
from uqmob_numpy_rover.outputs import add_waypoint_outputs, trajectory_dataset
from uqmob_numpy_rover.rover_backend import (
    DEFAULT_TERRAIN_OPTIONS,
    VALID_RANGES,
    RoverBackend,
    check_table_option,
    invalid_input_reasons,
    invalid_samples,
)
from uqmob_numpy_rover.scenario import RoverScenario
from uqmob_numpy_rover.simulation import ENGINES, JACOBIAN_METHODS, RoverSystem, run
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED
from uqmob_numpy_rover.step_size import DEFAULT_MIN_STEP_S, DEFAULT_STEP_TOLERANCE_M
from uqmob_terramechanics.protocol import TerrainModel
from uqmob_terramechanics.registry import DEFAULT_TERRAIN_MODEL

#: Options changed for the model instance that only linearises the wheel forces (the integrator's
#: Jacobians; the forces themselves use the force model). Three Gauss-Legendre nodes per side make
#: the exact derivatives cheaper; a 60 s traverse's final position moves by at most 0.014 mm against
#: Jacobians of the force model on both paper soils (docs/rover.md).
DEFAULT_JACOBIAN_OPTIONS: dict[str, dict[str, Any]] = {"ishigami-wheel": {"nodes": 3}}

# The defaults and input ranges live in rover_backend (shared with bullet-rover); still importable here.
__all__ = [
    "DEFAULT_JACOBIAN_OPTIONS",
    "DEFAULT_TERRAIN_OPTIONS",
    "VALID_RANGES",
    "NumpyRover",
    "invalid_samples",
]


class NumpyRover(RoverBackend):
    """The paper's rover on a planar slope, batched over samples (numpy + the terrain model's kernel).

    Parameters
    ----------
    terrain_model, terrain_options, damping_ratio, creep_speed, gravity, step_tolerance_m, min_step_s
        As for every rover backend (:class:`~uqmob_numpy_rover.rover_backend.RoverBackend`).
    jacobian_options : mapping, optional
        Options changed for the instance that computes the Jacobians (merged over
        :data:`DEFAULT_JACOBIAN_OPTIONS`; with no options at all the force model computes them too).
    jacobian_interval : int
        Integration steps between refreshes of the wheel-force Jacobians (default 1: every step).
        Reusing them saves three of the four terrain-model calls per step, but a stale Jacobian of
        such stiff forces can bias the result (see the step-size study in docs/rover.md).
    engine : {"numba", "numpy"}
        ``"numba"`` (default) steps with the compiled kernels of :mod:`uqmob_numpy_rover.kernels`;
        ``"numpy"`` with the readable numpy reference. They agree at round-off.
    jacobian : {"analytic", "finite-difference"}
        How the integrator gets the terrain forces' derivatives: exact ones for the
        ``ishigami-wheel`` model (its ``force_derivatives``; default, with
        forward differences for any other model) or forward differences always.

    Examples
    --------
    >>> import xarray as xr
    >>> rover = NumpyRover()
    >>> inputs = xr.Dataset({"cohesion": ("sample", [7000.0, 9000.0])})
    >>> out = rover.simulate(inputs, {"duration_s": 1.0, "slope_deg": 0.0})
    >>> out["x"].sizes, out["status"].values.tolist()
    (Frozen({'sample': 2, 'time': 3}), ['ok', 'ok'])
    """

    name = "numpy-rover"
    description = (
        "The paper's 4-wheeled rover on a planar slope, batched numpy dynamics with a terrain plug-in"
    )
    OPTIONS = (
        "terrain_model", "terrain_options", "jacobian_options", "damping_ratio", "creep_speed",
        "jacobian_interval", "gravity", "engine", "jacobian", "step_tolerance_m", "min_step_s",
    )  # fmt: skip
    LAZY_MODELS = ("_model", "_jacobian_model")
    #: Runs per batch for the runner: the paper's 500-run Monte Carlo took 15.8 s of simulation in
    #: batches of 63, 11.9 s in 125, 9.9 s in 250 and 8.8 s in one of 500 (2 numba threads); 256
    #: keeps most of that gain and still gives a long study several batches to resume from.
    preferred_batch_size = 256
    reports_waypoints = True
    #: A single sample and a batch large enough for numba's threads run different kernels.
    WARM_UP_BATCHES = (1, 2 * PARALLEL_MIN_SAMPLES)

    def __init__(
        self,
        terrain_model: str = DEFAULT_TERRAIN_MODEL,
        terrain_options: Mapping[str, Any] | None = None,
        jacobian_options: Mapping[str, Any] | None = None,
        damping_ratio: float = 0.5,
        creep_speed: float = DEFAULT_CREEP_SPEED,
        jacobian_interval: int = 1,
        gravity: float = 9.81,
        engine: str = "numba",
        jacobian: str = "analytic",
        step_tolerance_m: float = DEFAULT_STEP_TOLERANCE_M,
        min_step_s: float = DEFAULT_MIN_STEP_S,
    ) -> None:
        # Its own options first: the base class builds the terrain model, the slowest check.
        for option, value, allowed in (("engine", engine, ENGINES), ("jacobian", jacobian, JACOBIAN_METHODS)):
            if value not in allowed:
                raise UserInputError(
                    f"{self.name} option {option} = {value!r}: unknown {option}"
                    f"{did_you_mean(str(value), allowed)}; allowed: {', '.join(allowed)}"
                )
        integer = isinstance(jacobian_interval, numbers.Integral) and is_real_number(jacobian_interval)
        if not (integer and jacobian_interval >= 1):
            raise UserInputError(
                f"{self.name} option jacobian_interval = {jacobian_interval!r}: must be an integer >= 1"
            )
        own_jacobian_options = check_table_option(self.name, "jacobian_options", jacobian_options)
        super().__init__(
            terrain_model, terrain_options, damping_ratio, creep_speed, gravity, step_tolerance_m, min_step_s
        )
        self.jacobian_interval = int(jacobian_interval)
        self.engine = engine
        self.jacobian = jacobian
        self.jacobian_options = {
            **DEFAULT_JACOBIAN_OPTIONS.get(self.terrain_model, {}),
            **own_jacobian_options,
        }
        self._jacobian_model: TerrainModel | None = None
        self._jacobian_model = self.jacobian_model  # built now, as the force model is (see the base class)

    # -- declarations ---------------------------------------------------------------------------
    def example_inputs(self, n: int = 4) -> xr.Dataset:
        """``n`` samples spread around the paper's lunar case (cohesion, friction angle, body mass)."""
        steps = np.resize([-1.0, 0.0, 1.0, 0.5, -0.5, 0.25], n)
        params = self.parameters()
        data = {
            name: (SAMPLE, params[name].nominal * (1.0 + rel * steps), {"units": params[name].units})
            for name, rel in (("cohesion", 0.1), ("friction_angle", 0.1), ("body_mass", 0.05))
        }
        return xr.Dataset(data, coords={SAMPLE: np.arange(10, 10 + n)})

    def example_scenario(self) -> dict[str, Any]:
        """A short, cheap side-slope traverse for the conformance checks."""
        return {"duration_s": 1.0, "output_interval_s": 0.5, "dt_s": 0.02}

    @property
    def jacobian_model(self) -> TerrainModel | None:
        """The cheaper instance for the Jacobians, or None to use :attr:`model`."""
        if not self.jacobian_options:
            return None
        if self._jacobian_model is None:
            options = {**self.terrain_options, **self.jacobian_options}
            self._jacobian_model = self.build_model("jacobian_options", options)
        return self._jacobian_model

    # -- running --------------------------------------------------------------------------------
    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        """Run every sample of ``inputs`` under ``scenario`` in one batched simulation."""
        self.check_inputs(inputs, scenario)
        resolved, sc = self.scenario_to_run(scenario)
        params = self.parameters(resolved)
        values = self.parameter_values(inputs, resolved)
        reasons = invalid_input_reasons(values, params)
        failed = np.array([bool(reason) for reason in reasons])
        for name, p in params.items():  # a failed sample runs a harmless stand-in, reported as failed
            values[name] = np.where(failed, p.nominal, values[name])
        system = self.build_system(sc, values, inputs.sizes[SAMPLE])
        trajectory = run(system, sc.duration_s, sc.dt_s, sc.output_interval_s, self.jacobian_interval)
        status = [reason or ran for reason, ran in zip(reasons, trajectory.status, strict=True)]
        out = trajectory_dataset(trajectory, self.sample_coordinates(inputs), status, sc, backend=self.name)
        if sc.waypoints is not None:
            assert system.commands is not None
            out = add_waypoint_outputs(out, system.commands, trajectory)
        if failed.any():
            out = out.where(~xr.DataArray(failed, dims=SAMPLE))
            out["status"] = (SAMPLE, np.asarray(status, dtype=object), out["status"].attrs)
        return out

    def build_system(self, sc: RoverScenario, values: Mapping[str, np.ndarray], n: int) -> RoverSystem:
        """The batched rover for ``n`` samples with per-sample parameter ``values``."""
        soil, vehicle = self.sample_soil_and_vehicle(sc, values)
        return RoverSystem(
            vehicle=vehicle,
            soil=soil,
            model=self.model,
            slope=sc.slope(),
            drive=sc.drive(),
            n=n,
            gravity=self.gravity,
            damping_ratio=self.damping_ratio,
            creep_speed=self.creep_speed,
            jacobian_model=self.jacobian_model,
            engine=self.engine,
            jacobian=self.jacobian,
            terrain=sc.terrain,
            start=sc.start,
            soil_map=sc.soil_map,
            fields=self.field_values(sc, values, n),
            base_soil=sc.soil,
            commands=sc.commands(vehicle),
        )
