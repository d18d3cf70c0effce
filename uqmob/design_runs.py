"""Running a study's designs: the run cache, batches on an executor, and the warm-up before them.

Every part of uqmob that runs a design of a study -- each method of
:func:`uqmob.runner.run_study`, an adaptive PCE's later rounds (:mod:`uqmob.adaptive_runs`), the
hazards' surrogate check, and ``calibrate``'s designs (:class:`FolderDesignRunner`) -- goes through
one :class:`DesignRuns`:

- a design's runs are keyed (:func:`uqmob.store.run_keys`); those in the run cache are reused,
  each other distinct run is simulated once, in batches (:class:`BatchTask`) whose size depends only
  on the number of runs (:func:`default_batch_size`), so results are the same on every executor;
- before the first run it simulates, the study's backend is warmed up once, outside every
  method's time: the workers of a process or Dask executor start, import and build the backend
  and compile it (:class:`WorkerSetup`) *while* the main process runs the backend's own
  ``warm_up`` (a rover's step search), and the method's clock starts only when both are done; a
  warm-up that accepts ``simulate_many`` runs its probe runs on the executor too
  (:class:`SimulateOnExecutor`);
- every batch runs with what the warm-up chose (a rover's step for ``dt_s = "auto"``).

Examples
--------
>>> from uqmob.memory_cache import MemoryRunCache
>>> from uqmob.study import parse_study
>>> study = parse_study('''
... [study]
... name = "doc"
... backend = "ishigami"
... seed = 3
... [parameters.x1]
... distribution = "uniform"
... lower = -3.14159
... upper = 3.14159
... [[methods]]
... name = "mc"
... kind = "monte-carlo"
... samples = 8
... ''')
>>> runs = DesignRuns(study, cache=MemoryRunCache())
>>> design = study.make_methods()["mc"].design(1)
>>> first, again = runs.run(design), runs.run(design)
>>> first.reused, again.reused, again.runs["y"].equals(first.runs["y"])
(0, 8, True)
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import json
import math
import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, STATUS, contract_problems
from uqmob.errors import SimulationError, UserInputError
from uqmob.store import fill_missing_outputs, has_outputs, run_keys

#: ``simulate_many(requests)``: each ``(inputs, scenario)`` run as ``backend.simulate`` would, the
#: outputs in the same order (see :class:`SimulateOnExecutor`).
SimulateMany = Callable[[Sequence[tuple[xr.Dataset, Mapping[str, Any]]]], list[xr.Dataset]]

#: Batches per method, by default (see :func:`default_batch_size`); at most MAX_BATCH runs each.
BATCHES_PER_METHOD = 8
MAX_BATCH = 64


# -- one batch, on a worker -----------------------------------------------------------------------
@dataclass(frozen=True)
class BatchTask:
    """Everything a worker needs to run one batch (picklable).

    ``backend_class`` is the backend's class itself, sent so that a worker never has to look the
    name up: a class registered with :func:`uqmob.register_backend` in the main process reaches
    workers that never registered it. None: the worker looks ``backend`` up in its registry.
    """

    backend: str
    options_json: str
    scenario: Mapping[str, Any]
    inputs: xr.Dataset
    keys: tuple[str, ...]
    backend_class: type | None = None


@dataclass(frozen=True)
class BatchOutcome:
    keys: tuple[str, ...]
    outputs: xr.Dataset
    compute_time_s: float


@functools.lru_cache(maxsize=8)
def _backend(name: str, options_json: str, cls: type | None = None) -> Any:
    from uqmob.registry import construct_backend, load_backend

    if cls is not None:
        return construct_backend(cls, json.loads(options_json), name)
    return load_backend(name, json.loads(options_json))


def simulate_batch(task: BatchTask) -> BatchOutcome:
    """Run one batch; if the backend raises, run its samples one by one to isolate the failures.

    A sample whose run raises gets ``status = "<ExceptionType>: <message>"`` and no outputs.
    An output that breaks the data contract is a bug in the backend: :class:`SimulationError`.
    """
    t0 = time.perf_counter()
    backend = _backend(task.backend, task.options_json, task.backend_class)
    outputs = _simulate_isolating_failures(backend, task)
    return BatchOutcome(task.keys, outputs, time.perf_counter() - t0)


def _simulate_isolating_failures(backend: Any, task: BatchTask) -> xr.Dataset:
    inputs = task.inputs
    n = inputs.sizes[SAMPLE]
    try:
        out = backend.simulate(inputs, dict(task.scenario))
    except Exception as exc:  # a failed run is data; narrow it down to the samples that fail
        if n == 1:
            reason = f"{type(exc).__name__}: {exc}".replace("\n", " ")
            return xr.Dataset({STATUS: (SAMPLE, np.array([reason], dtype=object))}, coords=inputs.coords)
        pieces = [
            _simulate_isolating_failures(backend, _sub_task(task, i)) for i in range(inputs.sizes[SAMPLE])
        ]
        return combine_samples(pieces)
    problems = contract_problems(out, n_samples=n)
    if problems:
        raise SimulationError(f"backend {task.backend!r} broke the output contract: " + "; ".join(problems))
    return out


def _sub_task(task: BatchTask, i: int) -> BatchTask:
    return dataclasses.replace(task, inputs=task.inputs.isel({SAMPLE: [i]}), keys=(task.keys[i],))


def combine_samples(pieces: Sequence[xr.Dataset]) -> xr.Dataset:
    """Concatenate per-sample outputs along ``sample``; failed pieces get NaN outputs."""
    template = next((p for p in pieces if has_outputs(p)), pieces[0])
    filled = [fill_missing_outputs(p, template) for p in pieces]
    return xr.concat(filled, dim=SAMPLE, join="outer", data_vars="all", coords="minimal")


# -- batch sizes, the warm-up and its probes ------------------------------------------------------
def default_batch_size(n_runs: int, preferred: int | None = None) -> int:
    """About :data:`BATCHES_PER_METHOD` batches per method of at most :data:`MAX_BATCH` runs; or,
    for a backend that declares a ``preferred_batch_size``, batches of at most that many runs; in
    both cases as equal as possible.

    Eight batches give every worker of a small pool work (a 12-run PCE on a one-sample-at-a-time
    backend is 6 batches of 2, not one batch on one worker while the others wait), a progress bar
    and fine-grained resumption; a vectorised backend (the numpy rover advances all samples of a
    batch in one array step) asks for its large batches with ``preferred_batch_size``, and a
    one-at-a-time backend that starts up cheaply with ``preferred_batch_size = 1``. The size
    depends only on the number of runs, never on the executor or the number of workers, so
    batches -- and so results, even of a backend whose batched arithmetic differs from
    one-by-one in the last bit -- are the same however the study is run.

    Examples
    --------
    >>> [default_batch_size(n) for n in (1, 12, 100, 500, 2000)]
    [1, 2, 13, 63, 63]
    >>> [default_batch_size(n, preferred=256) for n in (12, 100, 500, 2000)]
    [12, 100, 250, 250]
    >>> default_batch_size(12, preferred=1)
    1
    """
    prefers = preferred is not None and preferred >= 1
    limit = preferred if prefers and preferred is not None else MAX_BATCH
    fewest = 1 if prefers else min(BATCHES_PER_METHOD, n_runs)
    batches = max(math.ceil(n_runs / limit), fewest, 1)
    return max(1, math.ceil(n_runs / batches))


def preferred_batch_size(backend: Any) -> int | None:
    """The backend's ``preferred_batch_size`` if it declares a positive integer one, else None."""
    value = getattr(backend, "preferred_batch_size", None)
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 1 else None


#: A warm-up that takes longer than this says what is going on.
WARM_UP_NOTE_AFTER_S = 2.0


def warm_up_backend(
    backend: Any,
    scenario: Mapping[str, Any],
    progress: Any | None = None,
    chosen: dict[str, Any] | None = None,
    inputs: xr.Dataset | None = None,
    simulate_many: SimulateMany | None = None,
) -> float:
    """Call the backend's optional ``warm_up(scenario)`` (see :mod:`uqmob.backend`); its wall time [s].

    If it takes more than :data:`WARM_UP_NOTE_AFTER_S`, ``progress.note`` says so while it runs.
    When the warm-up returns a mapping of scenario values it chose (a rover's ``{"dt_s": step}``
    for ``dt_s = "auto"``), they are put in ``chosen``: the runner sends them with every batch,
    so that worker processes run with them instead of each choosing again. A
    :class:`~uqmob.errors.UserInputError` from the warm-up (no step converged) stops the study;
    any other failure is noted and the study runs without the warm-up.

    ``inputs`` (probe inputs, :func:`probe_inputs`) and ``simulate_many`` (runs of the backend on
    the study's executor, :class:`SimulateOnExecutor`) are passed as keywords only to a warm-up
    whose signature names them.
    """
    warm_up = getattr(backend, "warm_up", None)
    if not callable(warm_up):
        return 0.0
    name = getattr(backend, "name", type(backend).__name__)
    timer = None
    if progress is not None and hasattr(progress, "note"):
        message = f"preparing {name} (compiling its kernels on first use; not counted in the method times)"
        timer = threading.Timer(WARM_UP_NOTE_AFTER_S, progress.note, args=(message,))
        timer.daemon = True
        timer.start()
    t0 = time.perf_counter()
    try:
        accepted = _parameter_names(warm_up)
        offered = {"inputs": inputs, "simulate_many": simulate_many}
        returned = warm_up(
            dict(scenario), **{k: v for k, v in offered.items() if v is not None and k in accepted}
        )
        if chosen is not None and isinstance(returned, Mapping):
            keys = backend.scenario_keys() if callable(getattr(backend, "scenario_keys", None)) else {}
            chosen.update({str(k): v for k, v in returned.items() if str(k) in keys})  # scenario values only
            if chosen and progress is not None and hasattr(progress, "note"):
                listed = ", ".join(f"{k} = {v!r}" for k, v in chosen.items())
                progress.note(f"{name} chose {listed} (from {dict(scenario)!r}); recorded with the results")
    except UserInputError:  # the study cannot run as given (no step converged): say so, stop
        raise
    except Exception as exc:  # only the timing is at stake: the real batches report a real fault
        message = f"{name}: warm-up failed ({type(exc).__name__}: {exc}); running without it"
        if progress is not None and hasattr(progress, "note"):
            progress.note(message)
        else:
            warnings.warn(message, stacklevel=2)
    finally:
        if timer is not None:
            timer.cancel()
    return time.perf_counter() - t0


def _parameter_names(fn: Any) -> set[str]:
    try:
        return set(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        return set()


#: Probability of each tail the warm-up's probe points sit at (one input at a time).
PROBE_TAIL = 1e-3


def probe_inputs(space: Any) -> xr.Dataset:
    """Points a backend's warm-up may try (e.g. to choose its step): the centre of every input's
    distribution, then each input alone at its 0.1 % and 99.9 % quantiles, the others at their centre.

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({"c": {"distribution": "normal", "mean": 10.0, "std": 1.0}})
    >>> [round(v, 3) for v in probe_inputs(space)["c"].values.tolist()]
    [10.0, 6.91, 13.09]
    """
    d = space.dimension
    u = np.full((d, 1 + 2 * d), 0.5)
    for i in range(d):
        u[i, 1 + 2 * i], u[i, 2 + 2 * i] = PROBE_TAIL, 1 - PROBE_TAIL
    return space.to_dataset(space.from_unit_cube(u))


def first_of_each_key(indices: list[int], keys: Sequence[str]) -> list[int]:
    """Drop repeated design points: each distinct run is simulated once."""
    seen: set[str] = set()
    unique = []
    for i in indices:
        if keys[i] not in seen:
            seen.add(keys[i])
            unique.append(i)
    return unique


# -- the workers, ready before the method's clock starts ----------------------------------------
#: How long the runner waits for the workers to be ready after its own warm-up [s]; past it the
#: runs start anyway (a worker that is still starting takes its first batch late, nothing worse).
WORKER_READY_TIMEOUT_S = 300.0


@dataclass(frozen=True)
class WorkerSetup:
    """What a worker does once, before its first batch (picklable; see :meth:`Executor.prepare`).

    It imports and builds the backend -- the very instance its batches then use (:func:`_backend`
    keeps one per backend name and options in each process, so the backend is never sent with
    the tasks) -- and, for a backend with a ``warm_up`` (it has something to compile or load),
    runs one sample of its ``example_scenario()`` at the nominal inputs: what a rover compiles
    for its first run (a one-step simulate would need to know the scenario's keys). Its failures
    are left to the real batches to report.

    Examples
    --------
    >>> WorkerSetup("ishigami", "{}")() >= 0.0
    True
    """

    backend: str
    options_json: str
    backend_class: type | None = None

    def __call__(self) -> float:
        t0 = time.perf_counter()
        backend = _backend(self.backend, self.options_json, self.backend_class)
        example = getattr(backend, "example_scenario", None)
        if callable(getattr(backend, "warm_up", None)) and callable(example):
            from uqmob.backend import nominal_inputs

            scenario = dict(example())
            backend.simulate(nominal_inputs(backend, 1, scenario), scenario)
        return time.perf_counter() - t0


def _simulate_plain(task: BatchTask) -> xr.Dataset:
    """``backend.simulate(inputs, scenario)`` in a worker, raising as it raises (for warm-ups)."""
    backend = _backend(task.backend, task.options_json, task.backend_class)
    return backend.simulate(task.inputs, dict(task.scenario))  # type: ignore[no-any-return]


@dataclass(frozen=True)
class SimulateOnExecutor:
    """``simulate_many``: the backend's runs of a warm-up on the study's executor, all at once.

    Called with a sequence of ``(inputs, scenario)``, it returns, in the same order, what
    ``backend.simulate(inputs, scenario)`` returns for each, and raises what it raises. Each
    request's samples are cut into batches as a method's runs are (:func:`default_batch_size`
    with the backend's ``preferred_batch_size``: one sample each for bullet-rover) and every batch
    of every request goes to the executor at once, so a rover's step search can run its probes
    at two steps on two workers side by side. The batches are the same on every executor, so is
    what the warm-up chooses. Nothing is cached.

    Examples
    --------
    >>> from uqmob.executors import SerialExecutor
    >>> many = SimulateOnExecutor(SerialExecutor(), "ishigami", "{}")
    >>> inputs = xr.Dataset({"x1": ("sample", [0.0, 1.0, 2.0])})
    >>> a, b = many([(inputs, {}), (inputs.isel(sample=[2]), {})])
    >>> a.sizes["sample"], bool(a["y"].isel(sample=[2]).equals(b["y"]))
    (3, True)
    """

    executor: Any
    backend: str
    options_json: str
    backend_class: type | None = None
    preferred: int | None = None

    def __call__(self, requests: Sequence[tuple[xr.Dataset, Mapping[str, Any]]]) -> list[xr.Dataset]:
        tasks: list[BatchTask] = []
        owners: list[int] = []
        for r, (inputs, scenario) in enumerate(requests):
            n = int(inputs.sizes[SAMPLE])
            size = default_batch_size(max(n, 1), self.preferred)
            for start in range(0, max(n, 1), size):
                part = inputs.isel({SAMPLE: slice(start, start + size)})
                keys = tuple(f"warm-up {r}, sample {i}" for i in range(start, min(start + size, n)))
                tasks.append(
                    BatchTask(self.backend, self.options_json, dict(scenario), part, keys, self.backend_class)
                )
                owners.append(r)
        pieces: list[xr.Dataset | None] = [None] * len(tasks)
        for i, out in self.executor.map(_simulate_plain, tasks):
            pieces[i] = out
        results = []
        for r in range(len(requests)):
            mine = [p for p, owner in zip(pieces, owners, strict=True) if owner == r and p is not None]
            results.append(mine[0] if len(mine) == 1 else combine_samples(mine))
        return results


class _Ready:
    """A preparation with nothing to wait for (a serial executor, or one without ``prepare``)."""

    def wait(self, timeout: float | None = None) -> list[str]:
        return []


def prepare_workers(executor: Any, setup: WorkerSetup) -> Any:
    """Start ``setup`` on every worker of ``executor`` in the background; a handle with ``wait()``.

    ``wait(timeout)`` returns once every worker has run it and lists what went wrong (nothing to
    act on: the batches report real faults). Executors without workers do nothing.
    """
    prepare = getattr(executor, "prepare", None)
    if not callable(prepare):
        return _Ready()
    return prepare(setup)


# -- running designs ------------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignPlan:
    """What :meth:`DesignRuns.run` is about to do with a design (told to its ``on_start``)."""

    keys: list[str]
    #: Samples (from ``start`` on) whose runs are in the cache.
    reused: int
    #: Distinct runs to simulate.
    simulate: int
    #: Of those, runs that failed before (retried: failed runs are never reused).
    retried: int


@dataclass(frozen=True)
class DesignOutcome:
    """A design's runs (every sample, from the cache), how many were reused, the warm-up's time."""

    keys: list[str]
    runs: xr.Dataset
    reused: int
    #: Seconds this call spent warming up (0 but for the first call that simulates).
    warm_up_s: float


class DesignRuns:
    """Runs designs of one study through its run cache and an executor (see the module docstring).

    Parameters
    ----------
    study
        The study (its backend, options, scenario and parameters).
    executor
        Where batches run; serial by default.
    cache
        A :class:`~uqmob.store.RunCache` or :class:`~uqmob.memory_cache.MemoryRunCache`; default
        a new memory cache.
    backend
        The study's backend, if already built (it is warmed up in this process).
    batch_size
        Runs per batch (``--batch-size``); default :func:`default_batch_size`.
    progress
        Gets ``note(text)`` about the warm-up, where it has one.
    """

    def __init__(
        self,
        study: Any,
        executor: Any | None = None,
        cache: Any | None = None,
        *,
        backend: Any | None = None,
        batch_size: int | None = None,
        progress: Any | None = None,
    ) -> None:
        from uqmob.executors import SerialExecutor
        from uqmob.memory_cache import MemoryRunCache
        from uqmob.registry import get_backend_class
        from uqmob.runner import study_run_context
        from uqmob.store import canonical_json

        self.study = study
        self.executor = executor if executor is not None else SerialExecutor()
        self.cache = cache if cache is not None else MemoryRunCache()
        self.backend = backend if backend is not None else study.make_backend()
        self.batch_size = batch_size
        self.progress = progress
        #: Sent to the workers with every batch: see :class:`BatchTask`.
        self.backend_class = get_backend_class(study.backend)
        self.context = study_run_context(study, self.backend)
        self.options_json = canonical_json(dict(study.backend_options))
        #: Scenario values the warm-up chose (a rover's step for ``dt_s = "auto"``).
        self.chosen: dict[str, Any] = {}
        self.warmed_up = False

    @property
    def scenario(self) -> dict[str, Any]:
        """The scenario every batch runs with: the study's, with what the warm-up chose."""
        return {**self.study.scenario, **self.chosen}

    def warm_up(self) -> float:
        """Warm up once (the workers and this process's backend, concurrently); seconds spent.

        Called by :meth:`run` before the first batch it simulates; the caller keeps these seconds
        out of its method's time. A :class:`~uqmob.errors.UserInputError` from the backend's
        warm-up (no step converged) is raised.
        """
        if self.warmed_up:
            return 0.0
        self.warmed_up = True
        t0 = time.perf_counter()
        workers = prepare_workers(
            self.executor, WorkerSetup(self.study.backend, self.options_json, self.backend_class)
        )
        probes = probe_inputs(self.study.parameter_space())  # e.g. the step must converge at the extremes too
        many = SimulateOnExecutor(
            self.executor,
            self.study.backend,
            self.options_json,
            self.backend_class,
            preferred_batch_size(self.backend),
        )
        try:
            warm_up_backend(self.backend, self.study.scenario, self.progress, self.chosen, probes, many)
        finally:
            problems = workers.wait(WORKER_READY_TIMEOUT_S)
        if problems and self.progress is not None and hasattr(self.progress, "note"):
            self.progress.note("workers: " + "; ".join(problems) + " (their first batches will say more)")
        return time.perf_counter() - t0

    def tasks(
        self, design: xr.Dataset, keys: Sequence[str], todo: Sequence[int], size: int
    ) -> list[BatchTask]:
        """The batches of ``design``'s samples ``todo``, ``size`` runs each."""
        scenario = self.scenario
        return [
            BatchTask(
                self.study.backend,
                self.options_json,
                dict(scenario),
                design.isel({SAMPLE: list(todo[i : i + size])}),
                tuple(keys[j] for j in todo[i : i + size]),
                self.backend_class,
            )
            for i in range(0, len(todo), size)
        ]

    def run(
        self,
        design: xr.Dataset,
        *,
        start: int = 0,
        on_start: Callable[[DesignPlan], None] | None = None,
        on_batch: Callable[[BatchOutcome], None] | None = None,
    ) -> DesignOutcome:
        """Run every sample of ``design`` not in the cache; every sample's runs, from the cache.

        Parameters
        ----------
        design
            The inputs (dim ``sample``).
        start
            Samples before it are known to be run already (an adaptive design's earlier rounds):
            they are neither counted as reused nor simulated, and the batch size follows the
            samples from ``start`` on.
        on_start
            Called with the :class:`DesignPlan` after the warm-up, before the first batch.
        on_batch
            Called with each finished batch, once it is in the cache (in whatever order batches
            finish).
        """
        keys = run_keys(self.context, design)
        done = self.cache.available(keys)
        new = range(start, len(keys))
        todo = first_of_each_key([i for i in new if keys[i] not in done], keys)
        failed_before = self.cache.failed(keys)
        warm_up_s = self.warm_up() if todo else 0.0
        plan = DesignPlan(
            keys,
            reused=sum(1 for i in new if keys[i] in done),
            simulate=len(todo),
            retried=sum(1 for i in todo if keys[i] in failed_before),
        )
        if on_start is not None:
            on_start(plan)
        size = self.batch_size or default_batch_size(max(len(new), 1), preferred_batch_size(self.backend))
        for _, outcome in self.executor.map(simulate_batch, self.tasks(design, keys, todo, size)):
            # failed runs are stored too (this invocation reports them) but never reused
            self.cache.put(list(outcome.keys), outcome.outputs, outcome.compute_time_s)
            if on_batch is not None:
                on_batch(outcome)
        return DesignOutcome(keys, self.cache.gather(keys), plan.reused, warm_up_s)

    def rerun(self, inputs: xr.Dataset) -> xr.Dataset:
        """Run ``inputs`` as one batch in this process, not cached (a surrogate check).

        With what the warm-up chose, so these runs are made as the design's were: if nothing
        was simulated yet (every run reused), the backend is warmed up here first, in this
        process only (the workers would have nothing to do).
        """
        if not self.warmed_up:
            self.warmed_up = True
            probes = probe_inputs(self.study.parameter_space())
            warm_up_backend(self.backend, self.study.scenario, self.progress, self.chosen, probes)
        keys = tuple(run_keys(self.context, inputs))
        task = BatchTask(
            self.study.backend, self.options_json, self.scenario, inputs, keys, self.backend_class
        )
        return simulate_batch(task).outputs


def method_view(runs: xr.Dataset) -> xr.Dataset:
    """Runs as a method sees them: without the cache's bookkeeping, each failed run's reason in ``status``."""
    from uqmob.contract import failure_reasons

    data = runs.drop_vars([v for v in ("run_key", "compute_time_s") if v in runs])
    data[STATUS] = (SAMPLE, np.array(failure_reasons(data), dtype=object))
    return data


class FolderDesignRunner:
    """Designs of ``study`` run through the run cache in ``runs_dir`` (created), on ``executor``.

    ``run(design)`` returns the runs as a method sees them (:func:`method_view`). What
    ``calibrate`` uses for its designs; a thin wrapper of :class:`DesignRuns`.
    """

    def __init__(self, study: Any, executor: Any, runs_dir: Any) -> None:
        from pathlib import Path

        from uqmob.store import RunCache

        Path(runs_dir).mkdir(parents=True, exist_ok=True)
        self.design_runs = DesignRuns(study, executor, RunCache(Path(runs_dir)))

    @property
    def chosen(self) -> dict[str, Any]:
        """Scenario values the warm-up chose."""
        return self.design_runs.chosen

    def run(self, design: xr.Dataset) -> xr.Dataset:
        return method_view(self.design_runs.run(design).runs)
