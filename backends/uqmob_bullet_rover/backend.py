"""The ``bullet-rover`` backend: ``numpy-rover``'s rover, scenario and outputs, with PyBullet dynamics.

Same scenario keys, uncertain parameters, terrain-model plug-in and output Dataset as
``numpy-rover`` (they are imported from it, not copied), so a study runs unchanged on either backend
and the two can be compared sample by sample. What differs is how the rover moves: a PyBullet
multibody (a body and four velocity-controlled revolute wheels) stepped by Bullet, see
``docs/backends.md (the two rover backends)``.

Samples run one at a time in this process's physics client (created on first use, emptied between
samples). Spread a batch over cores or machines with the runner's process or Dask executors; the
backend holds no client, so it pickles.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE
from uqmob.errors import UserInputError
from uqmob_bullet_rover.client import display_problem, import_pybullet
from uqmob_bullet_rover.traverse import DEFAULT_MAX_STEP, run_traverse, substeps
from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.outputs import add_waypoint_outputs, trajectory_dataset
from uqmob_numpy_rover.rover_backend import RoverBackend, check_number_option, invalid_input_reasons
from uqmob_numpy_rover.scenario import RoverScenario
from uqmob_numpy_rover.simulation import Trajectory, output_times
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED
from uqmob_numpy_rover.step_size import DEFAULT_MIN_STEP_S, DEFAULT_STEP_TOLERANCE_M
from uqmob_terramechanics.registry import DEFAULT_TERRAIN_MODEL


class BulletRover(RoverBackend):
    """The paper's rover on a planar slope as a PyBullet multibody, one sample at a time.

    Parameters
    ----------
    terrain_model, terrain_options, damping_ratio, creep_speed, gravity, step_tolerance_m, min_step_s
        As for every rover backend, and with the same defaults as ``numpy-rover``
        (:class:`~uqmob_numpy_rover.rover_backend.RoverBackend`).
    max_step_s : float
        Longest Bullet step [s] (default 2 ms): a fixed scenario ``dt_s`` is split into equal
        Bullet steps no longer than this, because the explicitly applied wheel forces need short
        steps. With ``dt_s = "auto"`` (the default) the search starts from it: the scenario step is
        then the Bullet step, halved until halving it moves no final position by
        ``step_tolerance_m`` (see :meth:`~uqmob_numpy_rover.rover_backend.RoverBackend.step_choice`).
    gui : bool
        Run the samples in PyBullet's GUI window, the terrain shown as a heightfield (default
        False: a DIRECT client, no window). Results are the same either way; it needs a display.

    Examples
    --------
    >>> import xarray as xr
    >>> rover = BulletRover()
    >>> inputs = xr.Dataset({"cohesion": ("sample", [7000.0, 9000.0])})
    >>> out = rover.simulate(inputs, {"duration_s": 0.2, "output_interval_s": 0.1, "dt_s": 0.01})
    >>> dict(out["x"].sizes), out["status"].values.tolist()
    ({'sample': 2, 'time': 3}, ['ok', 'ok'])
    """

    name = "bullet-rover"
    description = (
        "The paper's 4-wheeled rover as a PyBullet multibody (same scenario and outputs as numpy-rover)"
    )

    OPTIONS = (*RoverBackend.OPTIONS, "max_step_s", "gui")
    #: One sample at a time in this process: batches of one give every worker of a process or
    #: Dask executor its share of a small study (the runner cuts batches by this).
    preferred_batch_size = 1
    #: With ``waypoints``, the outputs gain ``cross_track_error`` and ``time_to_goal``.
    reports_waypoints = True
    #: The run cache's revision (see :mod:`uqmob.backend`): numpy-rover's 3 until 2026-12-24, 4
    #: since bullet-rover holds locked wheels stable (such runs moved).
    revision = 4

    def __init__(
        self,
        terrain_model: str = DEFAULT_TERRAIN_MODEL,
        terrain_options: Mapping[str, Any] | None = None,
        damping_ratio: float = 0.5,
        creep_speed: float = DEFAULT_CREEP_SPEED,
        gravity: float = 9.81,
        step_tolerance_m: float = DEFAULT_STEP_TOLERANCE_M,
        min_step_s: float = DEFAULT_MIN_STEP_S,
        max_step_s: float = DEFAULT_MAX_STEP,
        gui: bool = False,
    ) -> None:
        super().__init__(
            terrain_model, terrain_options, damping_ratio, creep_speed, gravity, step_tolerance_m, min_step_s
        )
        self.max_step_s = check_number_option(self.name, "max_step_s", max_step_s, positive=True)
        if not isinstance(gui, bool):
            raise UserInputError(f"{self.name} option gui = {gui!r}: must be true or false")
        self.gui = gui

    def auto_start_step(self) -> float:
        """``dt_s = "auto"`` starts from the longest Bullet step, ``max_step_s``."""
        return self.max_step_s

    def integration_step(self, sc: RoverScenario) -> float:
        """The Bullet step of a fixed ``dt_s``: ``dt_s`` split into parts no longer than ``max_step_s``."""
        return sc.dt_s / substeps(sc.dt_s, self.max_step_s)

    def example_scenario(self) -> dict[str, Any]:
        """A short, cheap side-slope traverse for the conformance checks (0.3 s, 300 Bullet steps)."""
        return {"duration_s": 0.3, "output_interval_s": 0.1, "dt_s": 0.01}

    # -- running --------------------------------------------------------------------------------
    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        """Run every sample of ``inputs`` under ``scenario``, one after the other in this process."""
        self.check_inputs(inputs, scenario)
        resolved, sc = self.scenario_to_run(scenario)
        import_pybullet()  # says what is missing before any work is done
        if self.gui and display_problem():
            raise UserInputError(
                f"{self.name} option gui = true: {display_problem()}; run without it, or where a display is"
            )
        params = self.parameters(resolved)
        values = self.parameter_values(inputs, resolved)
        n = inputs.sizes[SAMPLE]
        reasons = invalid_input_reasons(values, params)
        runs = []
        with _one_kernel_thread():
            for i in range(n):
                if reasons[i]:
                    runs.append(_failed(sc, reasons[i]))
                    continue
                runs.append(self._run_sample(sc, {name: float(v[i]) for name, v in values.items()}))
        trajectory = _concatenate(runs)
        sample = self.sample_coordinates(inputs)
        out = trajectory_dataset(trajectory, sample, trajectory.status, sc, backend=self.name)
        if sc.waypoints is not None:  # how well each run followed them, as numpy-rover reports it
            out = add_waypoint_outputs(out, sc.commands(), trajectory)
        out.attrs.update(max_step_s=self.max_step_s)
        return out

    def _run_sample(self, sc: RoverScenario, values: Mapping[str, float]) -> Trajectory:
        soil, vehicle = self.sample_soil_and_vehicle(sc, values)
        fields = self.field_values(sc, values, 1)
        try:
            return run_traverse(
                vehicle=vehicle,
                soil=soil,
                model=self.model,
                slope=sc.slope(),
                drive=sc.drive(),
                duration=sc.duration_s,
                dt=sc.dt_s,
                output_interval=sc.output_interval_s,
                gravity=self.gravity,
                damping_ratio=self.damping_ratio,
                creep_speed=self.creep_speed,
                max_step=self.max_step_s,
                terrain=sc.terrain,
                start=sc.start,
                soil_map=sc.soil_map,
                base_soil=sc.soil,
                fields=fields,
                field_grid=self._field_grid(sc) if fields else None,
                commands=None if sc.constant_drive else sc.commands(vehicle),
                gui=self.gui,
            )
        except UserInputError:
            raise
        except Exception as exc:  # one sample's numerical failure is data, not the batch's crash
            return _failed(sc, f"{type(exc).__name__}: {exc}")


def _failed(sc: RoverScenario, reason: str) -> Trajectory:
    """A one-sample trajectory of NaNs at the scenario's output times."""
    n_out = sc.n_outputs

    def nan(*shape: int) -> np.ndarray:
        return np.full((1, n_out, *shape), np.nan)

    nowhere = np.full((1, 3), np.nan)
    return Trajectory(
        time=output_times(n_out, sc.output_every, sc.dt_s),
        position=nan(3),
        roll_pitch_yaw=nan(3),
        slip_ratio=nan(4),
        slip_angle=nan(4),
        sinkage=nan(4),
        wheel_forces=nan(4, 4),
        energy=np.full((1, n_out), np.nan),
        status=[reason],
        final_state=RoverState(
            nowhere, np.full((1, 3, 3), np.nan), nowhere, nowhere, np.full((1, 4), np.nan)
        ),
    )


def _concatenate(runs: list[Trajectory]) -> Trajectory:
    """One-sample trajectories joined along the sample axis."""
    fields = ("position", "roll_pitch_yaw", "slip_ratio", "slip_angle", "sinkage", "wheel_forces", "energy")
    joined = {f: np.concatenate([getattr(r, f) for r in runs]) for f in fields}
    states = [r.final_state for r in runs]
    final = RoverState(
        *(
            np.concatenate([getattr(s, f) for s in states])
            for f in ("position", "rotation", "velocity", "angular_velocity", "wheel_angle")
        )
    )
    status = [s for r in runs for s in r.status]
    return Trajectory(time=runs[0].time, status=status, final_state=final, **joined)


@contextlib.contextmanager
def _one_kernel_thread() -> Iterator[None]:
    """Run the terrain model's compiled kernel on one thread while this process steps Bullet.

    Four wheels are too few to share between threads (a parallel launch costs more than the work),
    and the parallelism of a batch comes from processes, one sample at a time each.
    """
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)
