"""The study runner: the one place where a study's backend, parameters and methods meet.

:func:`run_study` draws each method's design from its own seed (derived from the study seed),
runs every sample not yet in the run cache on an executor in fixed-size batches, stores each
finished batch at once, then fits the method on the successful runs and writes
``DIR/<method>.nc``, ``DIR/summary.json`` and the report. A study killed at any moment and run
again redoes only the batches that had not finished.
:func:`load_study_run` rebuilds the same results from the store alone (``uqmob report``).

Examples
--------
>>> import tempfile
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
>>> out = run_study(study, tempfile.mkdtemp(), report=False)
>>> out.methods["mc"].n_runs, out.methods["mc"].reused_runs
(8, 0)

With no folder, the runs stay in memory and nothing is written; the numbers are the same:

>>> in_memory = run_study(study, None)
>>> in_memory.out_dir is None, in_memory.methods["mc"].runs["y"].equals(out.methods["mc"].runs["y"])
(True, True)
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import json
import math
import platform
import re
import threading
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import xarray as xr

from uqmob.adaptive_runs import grow_method_run, is_adaptive, with_loo_history
from uqmob.contract import OK, SAMPLE, STATUS, contract_problems, failure_reasons
from uqmob.errors import SimulationError, StudyError, UserInputError
from uqmob.executors import Executor, SerialExecutor
from uqmob.hazards.report import with_hazards
from uqmob.memory_cache import MemoryRunCache
from uqmob.store import (
    RUNS_DIR,
    RunCache,
    canonical_json,
    fill_missing_outputs,
    has_outputs,
    method_path,
    read_method_file,
    remove_stale_temporaries,
    run_context,
    run_keys,
    write_method_file,
)
from uqmob.study import Study, parse_study
from uqmob.study.analysis_outputs import BOOKKEEPING, analysis_output_problems
from uqmob.summary import SUMMARY

#: Batches per method, by default (see :func:`default_batch_size`); at most MAX_BATCH runs each.
BATCHES_PER_METHOD = 8
MAX_BATCH = 64


class Progress(Protocol):
    """What the runner tells whoever shows progress (the CLI's progress bar)."""

    def start_method(self, name: str, total: int, reused: int) -> None: ...

    def advance(self, runs: int) -> None: ...

    def end_method(self, name: str) -> None: ...

    # optional: ``note(text)`` shows a one-line message (e.g. "mc: 3 failed runs retried")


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


# -- a whole study, in this process ---------------------------------------------------------------
@dataclass
class MethodRun:
    """One method of a run study: its design, every run's outputs, the fitted result, timings."""

    name: str
    kind: str
    settings: Mapping[str, Any]
    design: xr.Dataset
    runs: xr.Dataset
    result: Any
    reused_runs: int
    wall_time_s: float
    statistics: xr.Dataset | None = None
    #: The hazard probabilities (:class:`uqmob.hazards.HazardReport`) when the study declares hazards.
    hazards: Any = None
    #: An adaptive PCE's runs, LOO error and degree per round (:mod:`uqmob.adaptive_runs`); else None.
    loo_history: xr.Dataset | None = None

    @property
    def n_runs(self) -> int:
        return int(self.design.sizes[SAMPLE])

    @property
    def failed_runs(self) -> int:
        return int((self.runs[STATUS] != "ok").sum())

    @property
    def simulation_time_s(self) -> float:
        """Compute time of this method's runs, summed over runs (reused ones included)."""
        return float(self.runs["compute_time_s"].sum()) if "compute_time_s" in self.runs else math.nan


@dataclass
class StudyRun:
    """A study's results, as run now or as read back from the store."""

    study: Study
    #: None for a study run in memory (``run_study(study, None)``).
    out_dir: Path | None
    methods: dict[str, MethodRun] = field(default_factory=dict)
    executor: str = "serial"
    #: Methods that failed while running: their error message and kind, by name.
    errors: dict[str, str] = field(default_factory=dict)
    kinds: dict[str, str] = field(default_factory=dict)
    #: Scenario values the backend's warm-up chose (a rover's step for ``dt_s = "auto"``).
    chosen_scenario: dict[str, Any] = field(default_factory=dict)

    @property
    def warnings(self) -> list[str]:
        """What a reader must know before believing the numbers, one line each: the study's own
        warnings (:attr:`uqmob.study.Study.warnings`) and every method with failed runs, how many,
        why, and which points a PCE with ``allow_failed_runs`` dropped (:func:`failure_warnings`).
        summary.json holds them as its top-level ``warnings``; the report shows them on top."""
        return [*getattr(self.study, "warnings", ()), *failure_warnings(self.methods.values())]


def failure_warnings(methods: Iterable[Any]) -> list[str]:
    """One line per method with failed runs: how many, why, and what its statistics then describe.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> runs = xr.Dataset({STATUS: (SAMPLE, np.array(["ok", "invalid input: c = -2", "ok"], dtype=object))})
    >>> run = SimpleNamespace(name="mc", kind="monte-carlo", runs=runs, failed_runs=1, n_runs=3, settings={})
    >>> failure_warnings([run])  # doctest: +NORMALIZE_WHITESPACE
    ["mc: 1 of 3 runs failed; why: 'invalid input: c = -2' (1 run); its statistics describe only the
      successful runs, i.e. the inputs where the model ran"]
    """
    from uqmob.methods import failed_points

    lines = []
    for run in methods:
        if not run.failed_runs:
            continue
        reasons = [str(r) for r in np.asarray(run.runs[STATUS].values).tolist()] if STATUS in run.runs else []
        line = f"{run.name}: {run.failed_runs} of {run.n_runs} runs failed{most_common_failures(reasons)}"
        if run.kind == "pce" and getattr(run, "design", None) is not None:
            dropped = failed_points(run.design, run.runs.drop_vars([v for v in BOOKKEEPING if v in run.runs]))
            shown = "; ".join(dropped[:5]) + (f"; and {len(dropped) - 5} more" if len(dropped) > 5 else "")
            line += f"; allow_failed_runs = true: the expansion was fitted without {shown}"
        else:
            line += "; its statistics describe only the successful runs, i.e. the inputs where the model ran"
        lines.append(line)
    return lines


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
) -> float:
    """Call the backend's optional ``warm_up(scenario)`` (see :mod:`uqmob.backend`); its wall time [s].

    If it takes more than :data:`WARM_UP_NOTE_AFTER_S`, ``progress.note`` says so while it runs.
    When the warm-up returns a mapping of scenario values it chose (a rover's ``{"dt_s": step}``
    for ``dt_s = "auto"``), they are put in ``chosen``: the runner sends them with every batch,
    so that worker processes run with them instead of each choosing again. A
    :class:`~uqmob.errors.UserInputError` from the warm-up (no step converged) stops the study;
    any other failure is noted and the study runs without the warm-up.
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
        takes_inputs = inputs is not None and "inputs" in _parameter_names(warm_up)
        returned = warm_up(dict(scenario), inputs=inputs) if takes_inputs else warm_up(dict(scenario))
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


def run_study(
    study: Study,
    out_dir: str | Path | None,
    executor: Executor | None = None,
    *,
    batch_size: int | None = None,
    progress: Progress | None = None,
    report: bool = True,
    fresh: bool = False,
) -> StudyRun:
    """Run every method of ``study``, store everything in ``out_dir`` and summarise it.

    Parameters
    ----------
    study
        A validated study (:func:`uqmob.study.load_study`).
    out_dir
        The result store; created if needed. Runs already in ``out_dir/runs`` are reused.
        None: keep the runs and results in memory and write nothing (no summary, no report).
    executor
        Where batches run (:func:`uqmob.executors.make_executor`); serial by default.
    batch_size
        Runs per batch; default :func:`default_batch_size`.
    progress
        Told about every finished batch.
    report
        Also write ``report.md`` with its figures and tables.
    fresh
        Ignore the runs stored in ``out_dir/runs`` and run everything again (``uqmob run --fresh``).

    Raises
    ------
    StudyError
        When ``[analysis]`` names outputs or a wheel the backend does not produce (checked on
        the first finished batch).
    SimulationError
        When a batch breaks the output contract or too few runs of a method succeed.
    """
    if study.route_studies:  # [[scenarios]]: each route run as a study of its own, then ranked
        from uqmob.routes_run import run_routes

        return run_routes(  # type: ignore[return-value]  # a RoutesRun, see uqmob.routes_run
            study, out_dir, executor, batch_size=batch_size, progress=progress, report=report, fresh=fresh
        )
    out = Path(out_dir) if out_dir is not None else None
    if out is not None and out.exists() and not out.is_dir():
        raise UserInputError(f"--out {out}: exists and is not a folder; give a folder (it is created)")
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserInputError(f"--out {out}: cannot create the folder: {exc.strerror or exc}") from exc
    executor = executor or SerialExecutor()
    if batch_size is not None and batch_size < 1:
        raise UserInputError(f"--batch-size {batch_size}: must be at least 1")
    backend = study.make_backend()  # fail here, in the main process, rather than on every worker
    methods = study.make_methods()
    cache: RunCache | MemoryRunCache
    if out is not None:
        # one writer per study folder: what a killed run left half-written is removed, and an old
        # summary never outlives the run that replaces it
        remove_stale_temporaries(out)
        remove_stale_temporaries(out / RUNS_DIR)
        (out / SUMMARY).unlink(missing_ok=True)
        cache = RunCache(out / RUNS_DIR)
    else:
        cache = MemoryRunCache()
    from uqmob.registry import get_backend_class

    backend_class = get_backend_class(study.backend)  # sent to the workers with every batch: see BatchTask
    context = study_run_context(study, backend)
    options_json = canonical_json(dict(study.backend_options))
    if fresh and isinstance(cache, RunCache):
        cache.ignore_stored()  # every run is made again; its batch files replace the old ones
    outputs_checked = False
    warmed_up = False
    batch_scenario = dict(study.scenario)
    study_run = StudyRun(study, out, executor=executor.describe())

    for spec in study.methods:
        method = methods[spec.name]
        t0 = time.perf_counter()
        design = method.design(spec.design_seed(study.seed))
        keys = run_keys(context, design)
        done = cache.available(keys)
        if not warmed_up and any(k not in done for k in keys):
            # outside the method's time; process workers then load the kernels numba cached on disk
            chosen: dict[str, Any] = {}
            probes = probe_inputs(study.parameter_space())  # e.g. the step must converge at the extremes too
            t0 += warm_up_backend(backend, study.scenario, progress, chosen, probes)
            batch_scenario.update(chosen)  # e.g. the step dt_s = "auto" chose, for every worker
            study_run.chosen_scenario = dict(chosen)
            warmed_up = True
        retried = len(cache.failed(keys))
        if retried and progress is not None and hasattr(progress, "note"):
            progress.note(f"{spec.name}: {retried} failed runs retried")
        reused = sum(1 for k in keys if k in done)
        todo = _first_of_each_key([i for i, k in enumerate(keys) if k not in done], keys)
        size = batch_size or default_batch_size(len(keys), preferred_batch_size(backend))
        tasks = [
            BatchTask(
                study.backend,
                options_json,
                dict(batch_scenario),
                design.isel({SAMPLE: todo[i : i + size]}),
                tuple(keys[j] for j in todo[i : i + size]),
                backend_class,
            )
            for i in range(0, len(todo), size)
        ]
        if progress:
            progress.start_method(spec.name, len(keys), reused)
        try:
            for _, outcome in executor.map(simulate_batch, tasks):
                # failed runs are stored too (this invocation reports them) but never reused
                cache.put(list(outcome.keys), outcome.outputs, outcome.compute_time_s)  # kept even if...
                if not outputs_checked and has_outputs(outcome.outputs):
                    check_outputs(study, outcome.outputs)  # ...[analysis] turns out wrong: fix it, rerun
                    outputs_checked = True
                if progress:
                    progress.advance(len(outcome.keys))
            runs = cache.gather(keys)
            if not outputs_checked and has_outputs(runs):
                check_outputs(study, runs)
                outputs_checked = True
            run = _analyze_method(study, spec, method, design, runs, reused, t0)
            if is_adaptive(method):  # target_loo: more runs, round by round, through the same cache
                run = grow_method_run(
                    study, spec, method, run, cache=cache, executor=executor, context=context,
                    options_json=options_json, backend_class=backend_class, batch_size=batch_size,
                    preferred=preferred_batch_size(backend), progress=progress, t0=t0,
                )  # fmt: skip
                design = run.design
        except SimulationError as exc:  # one failing method must not take the others with it
            study_run.errors[spec.name] = str(exc)
            study_run.kinds[spec.name] = spec.kind
            if progress:
                progress.end_method(spec.name)
            continue
        study_run.methods[spec.name] = run
        # -- hazards (uqmob.hazards, H7): once fitted; a PCE's surrogate check reruns the model here
        if study.hazards:
            from uqmob.hazards import estimate_hazards

            def rerun(inputs: xr.Dataset) -> xr.Dataset:  # one batch in this process, not cached
                keys = tuple(run_keys(context, inputs))
                scenario = dict(study.scenario)
                task = BatchTask(study.backend, options_json, scenario, inputs, keys, backend_class)
                return simulate_batch(task).outputs

            run.hazards = estimate_hazards(study.hazards, run.result, run.runs, simulate=rerun)
        # -- end hazards
        if out is not None:
            write_method_file(
                method_path(out, spec.name),
                design,
                run.runs,
                with_loo_history(with_hazards(run.result.to_dataset(), run.hazards), run.loo_history),
                provenance(study, run, study_run.executor, study_run.chosen_scenario),
            )
        if progress:
            progress.end_method(spec.name)

    if out is not None:
        finish(study_run, report=report and bool(study_run.methods))
    if study_run.errors:
        raise SimulationError(
            "; ".join(f"{name}: {message}" for name, message in study_run.errors.items())
            + (f" (the other methods finished; see {out / SUMMARY})" if out is not None else "")
        )
    return study_run


def most_common_failures(reasons: list[str], shown: int = 3) -> str:
    """``"; why: 'diverged ...' (12 runs), ..."`` for the commonest reasons a run failed, or ``""``.

    Reasons that differ only in their numbers (the time of a failure, a percentage, an input's
    value) count together, shown by their first example.

    Examples
    --------
    >>> most_common_failures(["ok", "stuck at t = 1.0 s", "stuck at t = 2.5 s", "diverged at t = 3.0 s"])
    "; why: 'stuck at t = 1.0 s' and alike (2 runs), 'diverged at t = 3.0 s' (1 run)"
    """
    failed = [r for r in reasons if r != OK]
    if not failed:
        return ""
    groups: dict[str, list[str]] = {}
    for reason in failed:
        groups.setdefault(re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "#", reason), []).append(reason)
    commonest = sorted(groups.values(), key=len, reverse=True)[:shown]

    def described(group: list[str]) -> str:
        alike = " and alike" if len(set(group)) > 1 else ""
        return f"{group[0]!r}{alike} ({len(group)} run{'s' if len(group) != 1 else ''})"

    listed = ", ".join(described(group) for group in commonest)
    return f"; why: {listed}"


def _analyze_method(
    study: Study, spec: Any, method: Any, design: xr.Dataset, runs: xr.Dataset, reused: int, t0: float
) -> MethodRun:
    """Fit ``method`` on the successful ``runs``; SimulationError when it cannot."""
    keys_n = int(design.sizes[SAMPLE])
    if not has_outputs(runs):
        reasons = sorted(set(np.asarray(runs[STATUS].values, dtype=str)))
        raise SimulationError(f"method {spec.name!r}: all {keys_n} runs failed: {'; '.join(reasons[:3])}")
    reasons = failure_reasons(runs.drop_vars(list(BOOKKEEPING)))
    runs[STATUS] = (SAMPLE, np.array(reasons, dtype=object))
    try:
        result = method.analyze(design, analysis_outputs(study, runs))
    except SimulationError as exc:
        raise SimulationError(f"method {spec.name!r}: {exc}{most_common_failures(reasons)}") from exc
    return MethodRun(
        spec.name, spec.kind, spec.settings(), design, runs, result, reused, time.perf_counter() - t0
    )


def normalised(value: Any) -> Any:
    """``value`` with every int that is a number written as a float, for cache keys.

    ``a = 7`` and ``a = 7.0`` in a study mean the same run, so they must hash the same.

    Examples
    --------
    >>> normalised({"a": 7, "b": [1, True, "x"], "c": 2.5})
    {'a': 7.0, 'b': [1.0, True, 'x'], 'c': 2.5}
    """
    if isinstance(value, bool):
        return value
    if isinstance(value, int | np.integer):
        return float(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if isinstance(value, Mapping):
        return {str(k): normalised(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [normalised(v) for v in value]
    return value


def resolved_options(cls: type, options: Mapping[str, Any]) -> dict[str, Any]:
    """The constructor arguments ``cls(**options)`` really gets, defaults filled in.

    Examples
    --------
    >>> class B:
    ...     def __init__(self, model="x", steps=10, **extra): ...
    >>> resolved_options(B, {"steps": 10}) == resolved_options(B, {}) == {"model": "x", "steps": 10}
    True
    """
    try:
        signature = inspect.signature(cls)
        bound = signature.bind(**dict(options))
    except (TypeError, ValueError):  # no signature, or options it rejects (the loader reports those)
        return dict(options)
    bound.apply_defaults()
    arguments: dict[str, Any] = {}
    for name, value in bound.arguments.items():
        kind = signature.parameters[name].kind
        if kind is inspect.Parameter.VAR_KEYWORD:
            arguments.update(value)
        elif kind is not inspect.Parameter.VAR_POSITIONAL:
            arguments[name] = value
    return arguments


def options_and_scenario_in_effect(study: Study, backend: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """The backend options and scenario ``study`` really runs with: the backend's defaults filled in.

    Options: the constructor's defaults, then the backend's ``effective_options()`` where it has
    them (internal defaults too, see the Backend protocol); scenario: ``resolve_scenario``'s.
    """
    resolver = getattr(backend, "resolve_scenario", None)
    scenario = dict(resolver(study.scenario)) if resolver else dict(study.scenario)
    options = resolved_options(type(backend), study.backend_options)
    effective = getattr(backend, "effective_options", None)
    if callable(effective):
        options = {**options, **effective()}
    return options, scenario


def study_run_context(study: Study, backend: Any | None = None) -> str:
    """The cache context of ``study``'s runs: the backend's name and code, and the options and
    scenario it really uses (defaults filled in, the backend's ``effective_options()`` where it
    has them, ints as floats).

    The code is the backend's :func:`~uqmob.registry.backend_identity` (distribution and version,
    and a hash of the source files of a package installed from a local directory), its
    ``revision``, and whatever its optional ``code_identity()`` names (a plugged-in terrain model,
    see :mod:`uqmob.backend`). So ``a = 7``, ``a = 7.0`` and ``a`` left out (default 7) share
    runs, while a changed default, an edited plugin or a new ``revision`` never reuses runs made
    under the old code.
    """
    name, options, scenario, code = study_run_identity(study, backend)
    return run_context(name, options, scenario, distribution=code)


def study_run_identity(study: Study, backend: Any | None = None) -> tuple[str, Any, Any, str]:
    """``(backend name, options, scenario, code)``: what :func:`study_run_context` hashes."""
    from uqmob.registry import backend_identity

    backend = backend if backend is not None else study.make_backend()
    options, scenario = options_and_scenario_in_effect(study, backend)
    code = backend_identity(study.backend)
    revision = getattr(backend, "revision", None)
    if isinstance(revision, str | int) and not isinstance(revision, bool):  # see the Backend protocol
        code = f"{code}; {study.backend} revision {revision}"
    for part in backend_code_identity(backend):
        code = f"{code}; {part}"
    return study.backend, normalised(options), normalised(dict(scenario)), code


def backend_code_identity(backend: Any) -> list[str]:
    """The strings of the backend's optional ``code_identity()`` (the code it runs besides its own).

    Anything else than a string or a sequence of strings is a bug in the backend.
    """
    method = getattr(backend, "code_identity", None)
    if not callable(method):
        return []
    value = method()
    parts = [value] if isinstance(value, str) else list(value)
    if not all(isinstance(part, str) for part in parts):
        raise SimulationError(
            f"backend {getattr(backend, 'name', type(backend).__name__)!r}: code_identity() must "
            f"return strings, got {value!r}"
        )
    return parts


def _first_of_each_key(indices: list[int], keys: Sequence[str]) -> list[int]:
    """Drop repeated design points: each distinct run is simulated once."""
    seen: set[str] = set()
    unique = []
    for i in indices:
        if keys[i] not in seen:
            seen.add(keys[i])
            unique.append(i)
    return unique


def finish(study_run: StudyRun, *, report: bool = True) -> None:
    """Write ``summary.json`` (and the report) from a run or re-read study."""
    from uqmob.summary import write_summary

    write_summary(study_run)
    if report:
        from uqmob.report import write_report

        write_report(study_run)


def analysis_outputs(study: Study, runs: xr.Dataset) -> xr.Dataset:
    """The runs restricted to the reported outputs (all outputs by default), with ``status``."""
    names = study.analysis.outputs
    data = runs.drop_vars([v for v in BOOKKEEPING if v in runs])
    if names is None:
        return data
    return data[[*names, STATUS]]


def check_outputs(study: Study, outputs: xr.Dataset) -> None:
    """Raise :class:`StudyError` if ``[analysis]`` names outputs or a wheel the backend lacks."""
    problems = analysis_output_problems(study.source, study.backend, study.analysis, outputs)
    if problems:
        raise StudyError(problems)


def package_versions(backend: str) -> dict[str, str]:
    """Versions of uqmob, its main dependencies and the backend's distribution."""
    from uqmob.registry import backend_identity

    versions = {"python": platform.python_version()}
    for package in ("uqmob", "numpy", "scipy", "xarray", "chaospy", "h5netcdf"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    versions[f"backend {backend}"] = backend_identity(backend)
    return versions


def provenance(
    study: Study, run: MethodRun, executor: str, chosen_scenario: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Root attrs of a method file: enough to rebuild the study and tell how it was run."""
    return {
        "study_name": study.name,
        "study_source": study.source,
        "study_dir": str(Path(study.source).resolve().parent),
        "study_text": study.text,
        "study_sha256": study.sha256,
        "backend": study.backend,
        "backend_options": dict(study.backend_options),
        "scenario": dict(study.scenario),
        "chosen_scenario": dict(chosen_scenario or {}),
        "seed": study.seed,
        "method": run.name,
        "kind": run.kind,
        "settings": dict(run.settings),
        "runs": run.n_runs,
        "failed_runs": run.failed_runs,
        "reused_runs": run.reused_runs,
        "wall_time_s": run.wall_time_s,
        "simulation_time_s": run.simulation_time_s,
        "executor": executor,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": package_versions(study.backend),
    }


def load_study_run(out_dir: str | Path) -> StudyRun:
    """Rebuild a run study from its store: the study from the stored text, results by refitting.

    Needs no backend: the fit uses only the stored design and runs.
    """
    out = Path(out_dir)
    files = sorted(p for p in out.glob("*.nc") if not p.name.startswith(".tmp-"))
    if not out.is_dir() or not files:
        raise UserInputError(f"{out}: no study results here (expected <method>.nc files from `uqmob run`)")
    stored = {}
    for path in files:
        design, runs, statistics, attrs = read_method_file(path)
        stored[str(attrs.get("method", path.stem))] = (design, runs, statistics, attrs)
    # A folder reused for an edited study may hold method files of an older version: report the newest.
    first = max((a for *_, a in stored.values()), key=lambda a: str(a.get("created", "")))
    stored = {k: v for k, v in stored.items() if v[3]["study_sha256"] == first["study_sha256"]}
    study = parse_study(
        first["study_text"],
        source=first["study_source"],
        base_dir=first["study_dir"],
        check_backend=False,
        check_files=False,
    )
    methods = study.make_methods()
    study_run = StudyRun(study, out, executor=str(first.get("executor", "")))
    chosen = first.get("chosen_scenario")
    if isinstance(chosen, Mapping):
        study_run.chosen_scenario = dict(chosen)
    for spec in study.methods:
        if spec.name not in stored:
            continue
        design, runs, statistics, attrs = stored[spec.name]
        runs[STATUS] = runs[STATUS].astype(object)
        result = methods[spec.name].analyze(design, analysis_outputs(study, runs))
        study_run.methods[spec.name] = MethodRun(
            spec.name,
            spec.kind,
            spec.settings(),
            design,
            runs,
            result,
            int(attrs.get("reused_runs", 0)),
            float(attrs.get("wall_time_s", math.nan)),
            statistics,
        )
    return study_run
