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

import inspect
import math
import platform
import re
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import xarray as xr

from uqmob.adaptive_runs import grow_method_run, is_adaptive, with_loo_history
from uqmob.contract import OK, SAMPLE, STATUS, failure_reasons

# where runs are made; the rest is importable from here too, where it was defined before
from uqmob.design_runs import (
    BATCHES_PER_METHOD,  # noqa: F401
    MAX_BATCH,  # noqa: F401
    PROBE_TAIL,  # noqa: F401
    WARM_UP_NOTE_AFTER_S,  # noqa: F401
    BatchOutcome,
    BatchTask,  # noqa: F401
    DesignPlan,
    DesignRuns,
    combine_samples,  # noqa: F401
    default_batch_size,  # noqa: F401
    first_of_each_key,  # noqa: F401
    preferred_batch_size,  # noqa: F401
    probe_inputs,  # noqa: F401
    simulate_batch,  # noqa: F401
    warm_up_backend,  # noqa: F401
)
from uqmob.errors import SimulationError, StudyError, UserInputError
from uqmob.executors import Executor, SerialExecutor
from uqmob.hazards.report import with_hazards
from uqmob.memory_cache import MemoryRunCache
from uqmob.store import (
    RUNS_DIR,
    RunCache,
    canonical_json,  # noqa: F401 (imported from here by calibrate)
    has_outputs,
    method_path,
    read_method_file,
    remove_stale_temporaries,
    run_context,
    write_method_file,
)
from uqmob.study import Study, parse_study
from uqmob.study.analysis_outputs import BOOKKEEPING, analysis_output_problems
from uqmob.summary import SUMMARY


class Progress(Protocol):
    """What the runner tells whoever shows progress (the CLI's progress bar)."""

    def start_method(self, name: str, total: int, reused: int) -> None: ...

    def advance(self, runs: int) -> None: ...

    def end_method(self, name: str) -> None: ...

    # optional: ``note(text)`` shows a one-line message (e.g. "mc: 3 failed runs retried")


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
    if fresh and isinstance(cache, RunCache):
        cache.ignore_stored()  # every run is made again; its batch files replace the old ones
    # the one place runs are made: cache, batches, and the warm-up before the first of them
    runs_of = DesignRuns(study, executor, cache, backend=backend, batch_size=batch_size, progress=progress)
    outputs_checked = False
    study_run = StudyRun(study, out, executor=executor.describe())
    if out is not None:  # the map a rover drove on, for the report's map figure (uqmob.study_map)
        from uqmob.study_map import write_map_layers

        write_map_layers(backend, study.scenario, out)

    for spec in study.methods:
        method = methods[spec.name]
        t0 = time.perf_counter()
        design = method.design(spec.design_seed(study.seed))

        def started(plan: DesignPlan, name: str = spec.name) -> None:
            if plan.retried and progress is not None and hasattr(progress, "note"):
                progress.note(f"{name}: {plan.retried} failed runs retried")
            if progress:
                progress.start_method(name, len(plan.keys), plan.reused)

        def finished(outcome: BatchOutcome) -> None:
            nonlocal outputs_checked
            if not outputs_checked and has_outputs(outcome.outputs):  # the batch is kept even if...
                check_outputs(study, outcome.outputs)  # ...[analysis] turns out wrong: fix it, rerun
                outputs_checked = True
            if progress:
                progress.advance(len(outcome.keys))

        try:
            made = runs_of.run(design, on_start=started, on_batch=finished)
            t0 += made.warm_up_s  # outside the method's time (the workers got ready meanwhile)
            study_run.chosen_scenario = dict(runs_of.chosen)
            if not outputs_checked and has_outputs(made.runs):
                check_outputs(study, made.runs)
                outputs_checked = True
            run = _analyze_method(study, spec, method, design, made.runs, made.reused, t0)
            if is_adaptive(method):  # target_loo: more runs, round by round, through the same cache
                run = grow_method_run(study, spec, method, run, runs_of, progress=progress, t0=t0)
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

            # one batch in this process, not cached, with the warm-up's choices
            run.hazards = estimate_hazards(study.hazards, run.result, run.runs, simulate=runs_of.rerun)
            study_run.chosen_scenario = dict(runs_of.chosen)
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
