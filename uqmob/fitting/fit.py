"""``uqmob fit``: fit a study's surrogate methods to given runs and write what ``uqmob run`` writes.

Every ``pce`` and ``kriging`` method of the study is fitted to the inputs and outputs read by
:func:`uqmob.fitting.runs.read_runs` (its ``design`` and ``samples`` settings do not apply: the
runs are what they are); sampling methods (``monte-carlo``, ``latin-hypercube``,
``sobol-sampling``) need their own designs and are left out, with a note. The results go to
``DIR/<method>.nc``, ``DIR/summary.json`` and ``DIR/report.md`` exactly as for ``uqmob run``
(``uqmob report DIR`` rebuilds them); the report's conditioning section gives the regression
matrix's condition number, since inputs that follow no design may determine the terms poorly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from uqmob.errors import SimulationError, UserInputError
from uqmob.fitting.runs import declared_output_units, read_runs
from uqmob.runner import MethodRun, StudyRun, analysis_outputs, finish, provenance
from uqmob.store import method_path, write_method_file
from uqmob.study import Study

#: Method kinds fitted to given runs.
FITTED_KINDS = ("pce", "kriging")


def fit_study(
    study: Study,
    runs_path: str | Path,
    out_dir: str | Path,
    *,
    report: bool = True,
    note: Callable[[str], object] | None = None,
) -> StudyRun:
    """Fit ``study``'s surrogate methods to the runs in ``runs_path``; results into ``out_dir``.

    ``note`` is told which methods are left out (sampling methods need their own designs).

    Raises
    ------
    UserInputError
        A bad runs file (missing parameter column, other units, NaN), or a study with no
        ``pce`` or ``kriging`` method.
    SimulationError
        A method cannot be fitted to these runs (too few, rank deficient); the others are kept.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from uqmob.study import parse_study
    >>> study = parse_study('''
    ... [study]
    ... name = "fit"
    ... backend = "ishigami"
    ... seed = 0
    ... [parameters.x1]
    ... distribution = "uniform"
    ... lower = -1.0
    ... upper = 1.0
    ... [[methods]]
    ... name = "pce"
    ... kind = "pce"
    ... order = 2
    ... ''', check_backend=False)
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "runs.csv").write_text("x1,y\\n-1,1\\n-0.5,0.25\\n0,0\\n0.5,0.25\\n1,1\\n")
    >>> result = fit_study(study, folder / "runs.csv", folder / "out", report=False)
    >>> round(float(result.methods["pce"].result.mean()["y"]), 6)  # E[x^2] for x ~ U(-1, 1)
    0.333333
    """
    out = Path(out_dir)
    fitted = [spec for spec in study.methods if spec.kind in FITTED_KINDS]
    if not fitted:
        kinds = ", ".join(sorted({spec.kind for spec in study.methods}))
        raise UserInputError(
            f"{study.source}: uqmob fit fits pce and kriging methods; this study has only {kinds}"
        )
    space = study.parameter_space()
    design, runs = read_runs(runs_path, space, study.analysis.outputs, _output_units(study))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"--out {out}: cannot create the folder: {exc.strerror or exc}") from exc
    skipped = [spec.name for spec in study.methods if spec.kind not in FITTED_KINDS]
    if skipped and note is not None:
        note(f"uqmob fit: {', '.join(skipped)} not fitted (sampling methods need their own designs)")
    methods = study.make_methods()
    study_run = StudyRun(study, out, executor=f"fit to {Path(runs_path).name}")
    for spec in fitted:
        t0 = time.perf_counter()
        try:
            result = methods[spec.name].analyze(design, analysis_outputs(study, runs))
        except SimulationError as exc:
            study_run.errors[spec.name] = str(exc)
            study_run.kinds[spec.name] = spec.kind
            continue
        run = MethodRun(
            spec.name, spec.kind, spec.settings(), design, runs, result, 0, time.perf_counter() - t0
        )
        study_run.methods[spec.name] = run
        attrs = provenance(study, run, study_run.executor)
        attrs["runs_file"] = str(Path(runs_path).resolve())
        write_method_file(method_path(out, spec.name), design, runs, result.to_dataset(), attrs)
    finish(study_run, report=report and bool(study_run.methods))
    if study_run.errors:
        raise SimulationError("; ".join(f"{name}: {message}" for name, message in study_run.errors.items()))
    return study_run


def _output_units(study: Study) -> dict[str, str] | None:
    """The units the study's backend declares for its outputs, ``None`` where it declares none.

    The runs were made elsewhere, so the backend need not be installed here: then (or when its
    template cannot be built) the output units go unchecked, as for a backend without a template.
    """
    try:
        backend = study.make_backend()
        return declared_output_units(backend, study.resolved_scenario or study.scenario)
    except Exception:  # not installed here, or options that fail: nothing declared to check against
        return None


__all__ = ["FITTED_KINDS", "fit_study"]
