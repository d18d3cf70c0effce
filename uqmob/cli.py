"""The ``uqmob`` command: run, validate, report and compare studies; list backends.

Exit status: 0 on success, 2 for an invalid study or command line (the message alone, no
traceback, on stderr), 1 for a failure while running. See ``docs/cli.md``.
"""

from __future__ import annotations

import argparse
import inspect
import os
import sys
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uqmob.errors import SimulationError, UqmobError, UserInputError, unknown_name_message

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse's own exits with 2 too; keep one style of message
        self.print_usage(sys.stderr)
        raise UserInputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uqmob`` (also documents the options in ``docs/cli.md``)."""
    from uqmob.executors import EXECUTORS

    parser = _Parser(prog="uqmob", description="Statistical mobility prediction studies.")
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")

    run = sub.add_parser("run", help="run a study and write its results, summary and report")
    run.add_argument("study", type=Path, metavar="STUDY.toml")
    run.add_argument("--out", type=Path, required=True, metavar="DIR", help="result folder (created)")
    run.add_argument("--executor", choices=EXECUTORS, default="serial", help="where runs execute")
    run.add_argument(
        "--workers", type=int, default=None, metavar="N", help="worker processes (default: CPUs)"
    )
    run.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="address of a running Dask scheduler"
    )
    run.add_argument(
        "--batch-size", type=int, default=None, metavar="N", help="runs per batch (default: auto)"
    )
    run.add_argument("--no-report", action="store_true", help="skip report.md and its figures")
    run.add_argument(
        "--fresh", action="store_true", help="ignore the run cache in DIR/runs: run everything again"
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    validate = sub.add_parser("validate", help="check a study file without running anything")
    validate.add_argument("study", type=Path, metavar="STUDY.toml")

    backends = sub.add_parser(
        "backends", help="list installed backends, or describe one: its options, scenario keys, parameters"
    )
    backends.add_argument("name", nargs="?", metavar="NAME", help="a backend to describe")

    report = sub.add_parser("report", help="regenerate DIR/summary.json and DIR/report.md from the store")
    report.add_argument("dir", type=Path, metavar="DIR")

    compare = sub.add_parser(
        "compare", help="compare finished studies side by side (e.g. one study on two backends)"
    )
    compare.add_argument("dirs", type=Path, nargs="+", metavar="DIR", help="result folders of `uqmob run`")
    compare.add_argument("--out", type=Path, required=True, metavar="DIR", help="where compare.md goes")

    fit = sub.add_parser("fit", help="fit a study's pce and kriging methods to existing runs (CSV or netCDF)")
    fit.add_argument("study", type=Path, metavar="STUDY.toml")
    fit.add_argument(
        "--runs", type=Path, required=True, metavar="RUNS.csv|RUNS.nc", help="the runs' inputs and outputs"
    )
    fit.add_argument("--out", type=Path, required=True, metavar="DIR", help="result folder (created)")
    fit.add_argument("--no-report", action="store_true", help="skip report.md and its figures")

    calibrate = sub.add_parser(
        "calibrate", help="calibrate a study's uncertain inputs on observed telemetry (Bayesian, MCMC)"
    )
    calibrate.add_argument("study", type=Path, metavar="STUDY.toml", help="the model and its prior")
    calibrate.add_argument(
        "--data", type=Path, required=True, metavar="OBS.csv|OBS.nc", help="observed outputs over time"
    )
    calibrate.add_argument("--out", type=Path, required=True, metavar="DIR", help="result folder (created)")
    calibrate.add_argument(
        "--predict",
        type=Path,
        default=None,
        metavar="NEXT.toml",
        help="then run this study with the posterior",
    )
    calibrate.add_argument("--executor", choices=EXECUTORS, default="serial", help="where runs execute")
    calibrate.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uqmob`` console script; returns the exit status.

    Set ``UQMOB_DEBUG=1`` to see the traceback of an internal error.
    """
    warnings.formatwarning = _one_line_warning
    try:
        return _dispatch(build_parser().parse_args(argv))
    except UserInputError as exc:
        print(exc, file=sys.stderr)  # the message alone: it names the file, key and value
        return EXIT_USAGE
    except (SimulationError, UqmobError) as exc:
        print(f"uqmob: run failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(
            "uqmob: interrupted; finished runs are cached, run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    except OSError as exc:  # a path the user gave (or the disk) said no: say which, no traceback
        if os.environ.get("UQMOB_DEBUG") == "1":
            traceback.print_exc()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"uqmob: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:  # a bug: a short message, the traceback on request
        if os.environ.get("UQMOB_DEBUG") == "1":
            traceback.print_exc()
        print(
            f"uqmob: internal error (please report; UQMOB_DEBUG=1 shows the traceback): "
            f"{type(exc).__name__}: {exc}",
            file=sys.stderr,
        )
        return EXIT_FAILURE


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    line: str | None = None,
) -> str:
    """Warnings as one line with no source line: they are messages for the user, not code."""
    text = str(message)
    return (text if text.startswith("uqmob") else f"uqmob: warning: {text}") + "\n"


def _dispatch(args: argparse.Namespace) -> int:
    if args.version:
        from uqmob import __version__

        print(f"uqmob {__version__}")
        return EXIT_OK
    if args.command == "validate":
        return _printing(_validate, args)
    if args.command == "backends":
        return _printing(lambda a: _describe_backend(a.name) if a.name else _backends(), args)
    if args.command == "run":
        return _run(args)
    if args.command == "report":
        return _report(args)
    if args.command == "compare":
        return _compare(args)
    if args.command == "fit":
        return _fit(args)
    if args.command == "calibrate":
        return _calibrate(args)
    build_parser().print_help(sys.stderr)
    return EXIT_USAGE


def _printing(command: Any, args: argparse.Namespace) -> int:
    """Run a command that only prints; a reader that closes the pipe (``| head``) ends it quietly."""
    try:
        return int(command(args))
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return EXIT_OK


def _validate(args: argparse.Namespace) -> int:
    from uqmob.study import load_study

    study = load_study(args.study)
    methods = study.make_methods()
    runs = sum(m.n_runs for m in methods.values())
    listing = ", ".join(f"{name} ({m.kind}, {m.n_runs} runs)" for name, m in methods.items())
    print(f"{args.study}: valid: study {study.name!r} on backend {study.backend!r}; {runs} runs: {listing}")
    for line in study.warnings:  # too small to refuse the study, worth knowing before it runs
        print(f"warning: {line}")
    named = [k for k in ("outputs", "wheel") if getattr(study.analysis, k) is not None]
    declared = callable(getattr(study.make_backend(), "output_template", None))  # checked already
    if named and not declared:
        # a backend's outputs and wheels are known only from its results, so nothing runs here
        print(
            f"note: [analysis].{' and '.join(named)} are checked against the backend's outputs when "
            "`uqmob run` finishes its first batch"
        )
    return EXIT_OK


def _backends() -> int:
    from uqmob.registry import list_backends

    backends = list_backends()
    if not backends:
        print("no backends installed")
    width = max((len(n) for n in backends), default=0)
    for name, entry in sorted(backends.items()):
        print(f"{name:{width}s}  {entry.description}  [{entry.distribution}]")
    return EXIT_OK


def _as_toml(value: object) -> str:
    """A default as a study file writes it (``"text"``, ``true``); ``(none)`` where there is none."""
    from uqmob.report.study_record import value_text

    return "(none)" if value is None or value is inspect.Parameter.empty else value_text(value)


def _describe_backend(name: str) -> int:
    """What a study can set for backend ``name`` and what it gives: ``[backend]`` options,
    ``[scenario]`` keys, parameters (nominal values per choice of a scenario key that has a finite
    set of choices, such as a rover's soil presets) and outputs (where the backend declares them)."""
    from uqmob.registry import backend_names, get_backend_class

    installed = backend_names()
    if name not in installed:
        raise UserInputError(unknown_name_message("backend", name, installed))
    cls = get_backend_class(name)
    backend = cls()
    print(f"{name}: {getattr(cls, 'description', '')}".rstrip())
    # the defaults in effect where the backend says (a rover's terrain options), else the signature's
    effective = getattr(backend, "effective_options", None)
    in_effect = dict(effective()) if callable(effective) else {}
    keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    options = [p for p in inspect.signature(cls).parameters.values() if p.kind in keyword]
    sections: list[tuple[str, list[tuple[str, ...]]]] = [
        (
            "[backend] options (default)",
            [(p.name, _as_toml(in_effect.get(p.name, p.default)), "") for p in options],
        ),
        (
            "[scenario] keys (default)",
            [(k.name, _as_toml(k.default), k.description) for k in backend.scenario_keys().values()],
        ),
        *_parameter_sections(backend),
        _output_section(backend),
    ]
    for title, rows in sections:
        print(f"\n{title}:")
        if not rows:
            print("  (none)")
        widths = [max((len(r[i]) for r in rows), default=0) for i in range(len(rows[0]) - 1)] if rows else []
        for *cells, text in rows:
            line = "  ".join(f"{cell:{width}s}" for cell, width in zip(cells, widths, strict=True))
            print(f"  {line}  {text}".rstrip())
    return EXIT_OK


def _with_range(info: Any) -> str:
    """A parameter's description, with its valid range when the backend declares one."""
    bounded = getattr(info, "bounded", False)
    return f"{info.description} (valid: {info.range_text()})" if bounded else str(info.description)


def _parameter_sections(backend: Any) -> list[tuple[str, list[tuple[str, ...]]]]:
    """The parameters with their units and nominal values: one column per choice of each scenario
    key the backend lists in its optional ``scenario_choices()`` (else the default scenario's)."""
    choices_of = getattr(backend, "scenario_choices", None)
    choices = {k: list(v) for k, v in (choices_of() if callable(choices_of) else {}).items() if len(v)}
    default = backend.parameters()
    if not choices:
        rows: list[tuple[str, ...]] = [
            (p.name, f"{p.units or '-'}, {p.nominal:g}", _with_range(p)) for p in default.values()
        ]
        return [("[parameters.NAME] (units, nominal)", rows)]
    sections = []
    for key, values in choices.items():
        nominal = {value: backend.parameters({key: value}) for value in values}
        header = ("", "units", *(str(v) for v in values), "")
        table: list[tuple[str, ...]] = [
            (
                p.name,
                p.units or "-",
                *(f"{nominal[v][p.name].nominal:g}" if p.name in nominal[v] else "-" for v in values),
                _with_range(p),
            )
            for p in default.values()
        ]
        sections.append((f"[parameters.NAME] (units, nominal for each [scenario].{key})", [header, *table]))
    return sections


def _output_section(backend: Any) -> tuple[str, list[tuple[str, ...]]]:
    """The outputs of the default scenario, from the backend's optional ``output_template``."""
    template = getattr(backend, "output_template", None)
    title = "outputs (dims, units)"
    if not callable(template):
        return "outputs", [("not declared by the backend (no output_template); a run's results list them",)]
    outputs = template({})
    rows: list[tuple[str, ...]] = [
        (
            str(var_name),
            "(" + ", ".join(str(d) for d in var.dims if d != "sample") + ")",
            str(var.attrs.get("units", "")) or "-",
            str(var.attrs.get("long_name", "")),
        )
        for var_name, var in outputs.data_vars.items()
        if var_name != "status"
    ]
    return title, rows


def _run(args: argparse.Namespace) -> int:
    from uqmob.api import load_study, run
    from uqmob.executors import make_executor

    study = load_study(args.study)
    if args.out.exists() and not args.out.is_dir():
        raise UserInputError(f"--out {args.out}: exists and is not a folder; give a folder (it is created)")
    progress: Any = _Notes() if args.quiet else _ProgressBar()
    with make_executor(args.executor, args.workers, args.scheduler) as executor:
        print(
            f"uqmob: running {study.name!r} on {study.backend!r} with {executor.describe()}", file=sys.stderr
        )
        try:
            result = run(
                study,
                args.out,
                executor=executor,
                batch_size=args.batch_size,
                progress=progress,
                report=not args.no_report,
                fresh=args.fresh,
            )
        finally:
            progress.stop()
    if not hasattr(result, "method_runs"):  # [[scenarios]]: a RoutesRun (uqmob.routes_run), safest first
        for row in result.ranking:
            interval = row.get("interval_95")
            shown = f" (95 %: {interval[0]:.3g} to {interval[1]:.3g})" if interval else ""
            print(f"{row['rank']}. {row['scenario']}: P(any hazard) = {row['probability']}{shown}")
    for name, method_run in getattr(result, "method_runs", {}).items():
        print(
            f"{name}: {method_run.n_runs} runs ({method_run.failed_runs} failed, "
            f"{method_run.reused_runs} reused from the cache), {method_run.wall_time_s:.2f} s"
        )
    print(
        f"results: {Path(args.out) / 'summary.json'}"
        + ("" if args.no_report else f", {Path(args.out) / 'report.md'}")
    )
    return EXIT_OK


def _report(args: argparse.Namespace) -> int:
    from uqmob.report.stored_routes import rewrite_routes_report, stored_routes

    if stored_routes(Path(args.dir)) is not None:  # [[scenarios]]: every route's, then the ranking's
        print(f"report: {rewrite_routes_report(args.dir)}")
        return EXIT_OK
    from uqmob.api import open_results

    print(f"report: {open_results(args.dir).write_report()}")
    return EXIT_OK


def _fit(args: argparse.Namespace) -> int:
    from uqmob.fitting import fit_study
    from uqmob.study import load_study

    study_run = fit_study(
        load_study(args.study, check_backend=False),
        args.runs,
        args.out,
        report=not args.no_report,
        note=lambda text: print(text, file=sys.stderr),
    )
    for name, method_run in study_run.methods.items():
        print(f"{name}: fitted to {method_run.n_runs} runs ({method_run.failed_runs} failed)")
    print(
        f"results: {Path(args.out) / 'summary.json'}"
        + ("" if args.no_report else f", {Path(args.out) / 'report.md'}")
    )
    return EXIT_OK


def _calibrate(args: argparse.Namespace) -> int:
    from uqmob.calibration import calibrate, read_observations
    from uqmob.executors import make_executor
    from uqmob.study import load_study

    study = load_study(args.study)
    next_study = load_study(args.predict) if args.predict is not None else None  # fail before running
    observations = read_observations(args.data)
    with make_executor(args.executor, args.workers) as executor:
        result = calibrate(study, observations, out=args.out, executor=executor)
        for name, p in result.summary["parameters"].items():
            low, high = p["interval_95"]
            print(
                f"{name}: {p['mean']:.6g} +- {p['std']:.3g} {p['units']} (95 %: {low:.6g} to {high:.6g}; "
                f"prior {p['prior_mean']:.6g} +- {p['prior_std']:.3g})"
            )
        for line in result.warnings:
            print(f"uqmob: warning: {line}", file=sys.stderr)
        print(f"posterior: {args.out / 'posterior.json'}")
        if next_study is not None:
            from uqmob.calibration.predict import predict

            written = predict(next_study, result, args.out, executor)
            print(f"prediction with the prior and the posterior: {written['comparison']}")
    return EXIT_OK


def _compare(args: argparse.Namespace) -> int:
    from uqmob.report.compare import write_comparison

    print(f"comparison: {write_comparison(args.dirs, args.out)}")
    return EXIT_OK


class _Notes:
    """No progress bar (``--quiet``), but the runner's notes still reach stderr."""

    def start_method(self, name: str, total: int, reused: int) -> None: ...

    def advance(self, runs: int) -> None: ...

    def end_method(self, name: str) -> None: ...

    def note(self, text: str) -> None:
        print(f"uqmob: {text}", file=sys.stderr)

    def stop(self) -> None: ...


class _ProgressBar:
    """A rich progress bar on stderr, one task per method."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self._progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self._task: Any = None
        self._started = False

    def start_method(self, name: str, total: int, reused: int) -> None:
        if not self._started:
            self._progress.start()
            self._started = True
        label = f"{name}" + (f" ({reused} reused)" if reused else "")
        self._task = self._progress.add_task(label, total=total, completed=reused)

    def advance(self, runs: int) -> None:
        self._progress.advance(self._task, runs)

    def note(self, text: str) -> None:
        self._progress.console.print(f"uqmob: {text}", markup=False, highlight=False)

    def end_method(self, name: str) -> None:
        # repeated design points run once, so the count may stop short of the total
        self._progress.update(self._task, completed=self._progress.tasks[-1].total)
        self._progress.refresh()

    def stop(self) -> None:
        if self._started:
            self._progress.stop()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
