"""The Python API: load a study, run it, read its results; the CLI is a thin layer over it.

- :func:`load_study` takes a study file, its TOML text or a plain dict (from a notebook), and
  validates it like ``uqmob validate``; the dict may name its backend by a class instead of a name.
- :func:`run` runs it in memory (``out=None``: no files) or into a result folder, on any executor,
  and returns a :class:`~uqmob.study_results.StudyResults` whose methods give xarray Datasets.
- :func:`open_results` reopens a stored study's folder as the same kind of object.

See ``docs/python.md``.

Examples
--------
>>> study = load_study({
...     "study": {"name": "doc", "backend": "ishigami", "seed": 1},
...     "parameters": {"x1": {"distribution": "uniform", "lower": -3.14159, "upper": 3.14159}},
...     "methods": [{"name": "pce", "kind": "pce", "order": 3}],
... })
>>> results = run(study)
>>> results.methods, results.out_dir
(('pce',), None)
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uqmob.errors import StudyError, UserInputError, toml_key
from uqmob.executors import Executor, make_executor
from uqmob.study import Study, parse_study
from uqmob.study import load_study as load_study_file
from uqmob.study_results import StudyResults

__all__ = ["load_study", "open_results", "run", "study_toml"]

#: The default ``source`` of a study given as a dict or as TOML text (it starts every message).
DICT_SOURCE = "<study dict>"
TEXT_SOURCE = "<study text>"


def load_study(
    study: Study | str | Path | Mapping[str, Any],
    *,
    source: str | None = None,
    base_dir: str | Path | None = None,
) -> Study:
    """A validated :class:`~uqmob.study.Study` from a file, TOML text or a dict.

    Parameters
    ----------
    study
        A path to a study file (``str`` or :class:`~pathlib.Path`); TOML text (a ``str`` holding a
        newline); or a dict with the tables of a study file (``{"study": {...}, "parameters":
        {...}, "methods": [...]}``, see ``docs/study-files.md``). In a dict, ``["study"]["backend"]``
        may be a backend class instead of a name: it is registered with
        :func:`uqmob.register_backend` under its ``name``. A :class:`Study` is returned as is.
    source
        What messages call the study (default: the path, ``"<study text>"`` or ``"<study dict>"``).
    base_dir
        The folder ``[analysis].measured_path`` is relative to (default: the file's folder, else the
        working directory).

    Raises
    ------
    StudyError
        Every problem at once, one line each, naming the source, the key and the value.

    Examples
    --------
    >>> load_study({"study": {"name": "s", "backend": "ishigami", "seed": "one"},
    ...             "parameters": {}, "methods": []}, source="my notebook")
    Traceback (most recent call last):
    ...
    uqmob.errors.StudyError: my notebook: [study].seed = 'one': must be a valid integer
    my notebook: [parameters] = {}: must have at least 1 entry
    my notebook: [methods] = []: must have at least 1 entry
    """
    if isinstance(study, Study):
        return study
    if isinstance(study, Mapping):
        where = source or DICT_SOURCE
        return parse_study(study_toml(_with_backend_name(study, where), where), where, base_dir or ".")
    if isinstance(study, str) and "\n" in study:
        return parse_study(study, source or TEXT_SOURCE, base_dir or ".")
    if isinstance(study, str | Path):
        if source is None and base_dir is None:
            return load_study_file(study)
        path = Path(study)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise StudyError([f"{path}: cannot read the study file: {exc.strerror or exc}"]) from exc
        return parse_study(text, source or str(path), base_dir or path.parent)
    raise UserInputError(
        f"load_study: a study is a path, TOML text or a dict of its tables, got {type(study).__name__}"
    )


def _with_backend_name(data: Mapping[str, Any], source: str) -> Mapping[str, Any]:
    """``data`` with a backend class in ``[study].backend`` registered and replaced by its name."""
    table = data.get("study")
    if not isinstance(table, Mapping):
        return data
    backend = table.get("backend")
    if not isinstance(backend, type):
        if backend is not None and not isinstance(backend, str) and hasattr(backend, "simulate"):
            raise StudyError(
                [
                    f"{source}: [study].backend = {type(backend).__name__}(...): give the backend's "
                    "class (or its registered name), not an instance; its options go in the "
                    "'backend' table"
                ]
            )
        return data
    from uqmob.registry import register_backend

    try:
        register_backend(backend)
    except UserInputError as exc:
        raise StudyError([f"{source}: [study].backend = {backend.__qualname__}: {exc}"]) from exc
    return {**data, "study": {**table, "backend": backend.name}}  # type: ignore[attr-defined]


def study_toml(data: Mapping[str, Any], source: str = DICT_SOURCE) -> str:
    """A study given as a dict, written as the TOML file it stands for (kept for provenance).

    Raises
    ------
    StudyError
        For a value TOML cannot hold (None, an object), naming its key.

    Examples
    --------
    >>> print(study_toml({"study": {"name": "s"}, "parameters": {"a b": {"mean": 1.5}},
    ...                   "methods": [{"name": "mc", "samples": 8}]}))
    [study]
    name = "s"
    <BLANKLINE>
    [parameters."a b"]
    mean = 1.5
    <BLANKLINE>
    [[methods]]
    name = "mc"
    samples = 8
    <BLANKLINE>
    """
    problems: list[str] = []
    lines: list[str] = []

    def value(v: Any, where: str) -> str:
        if hasattr(v, "item") and callable(v.item) and getattr(v, "ndim", None) == 0:
            v = v.item()  # a numpy scalar
        if callable(getattr(v, "tolist", None)) and getattr(v, "ndim", 0) >= 1:
            v = v.tolist()  # a numpy array of any dimension (a correlation matrix): nested lists
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)  # a TOML basic string: quotes and controls escaped
        if isinstance(v, Path):
            return json.dumps(str(v), ensure_ascii=False)
        if isinstance(v, Mapping):
            items = ", ".join(f"{toml_key(k)} = {value(x, f'{where}.{k}')}" for k, x in v.items())
            return "{" + items + "}"
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x, f"{where}[{i}]") for i, x in enumerate(list(v))) + "]"
        problems.append(
            f"{source}: {where} = {v!r:.60}: a study value is a number, string, boolean, list or table"
        )
        return '""'

    def table(path: list[str], mapping: Mapping[str, Any], header: str, in_array: bool = False) -> None:
        # sub-tables of a table become [a.b] tables; in an array of tables, inline tables
        nested = [(k, v) for k, v in mapping.items() if isinstance(v, Mapping) and not in_array]
        plain = [(k, v) for k, v in mapping.items() if not (isinstance(v, Mapping) and not in_array)]
        if plain or not nested:  # a table holding only tables needs no header of its own
            lines.append(header)
            lines.extend(f"{toml_key(k)} = {value(v, _where(path, str(k)))}" for k, v in plain)
            lines.append("")
        for k, v in nested:
            table([*path, str(k)], v, f"[{'.'.join(toml_key(p) for p in [*path, k])}]")

    for key, v in data.items():
        if not isinstance(v, Mapping) and not _array_of_tables(v):
            lines.append(f"{toml_key(key)} = {value(v, str(key))}")
    if lines:
        lines.append("")
    for key, v in data.items():
        if isinstance(v, Mapping):
            table([str(key)], v, f"[{toml_key(key)}]")
        elif _array_of_tables(v):
            for i, item in enumerate(v):
                table([str(key), str(i)], item, f"[[{toml_key(key)}]]", in_array=True)
    if problems:
        raise StudyError(problems)
    text = "\n".join(lines)
    tomllib.loads(text)  # written by the rules above, so it parses; a bug here must not pass silently
    return text


def _where(path: list[str], key: str) -> str:
    """``[parameters.cohesion].mean`` or ``methods[0].samples``, as the loader's messages write keys."""
    if len(path) == 2 and path[1].isdigit():
        return f"{path[0]}[{path[1]}].{key}"
    return f"[{'.'.join(toml_key(p) for p in path)}].{toml_key(key)}"


def _array_of_tables(value: Any) -> bool:
    return isinstance(value, list | tuple) and bool(value) and all(isinstance(v, Mapping) for v in value)


def run(
    study: Study | str | Path | Mapping[str, Any],
    out: str | Path | None = None,
    *,
    executor: str | Executor = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    batch_size: int | None = None,
    progress: Any | None = None,
    report: bool = True,
    **options: Any,
) -> Any:
    """Run every method of ``study`` and return its results.

    A study with ``[[scenarios]]`` runs every route (:mod:`uqmob.routes_run`) and returns a
    :class:`~uqmob.routes_run.RoutesRun` instead: ``routes`` (each route's run), ``summary``
    and ``ranking``.

    Parameters
    ----------
    study
        A :class:`~uqmob.study.Study`, or anything :func:`load_study` takes.
    out
        None (default): everything stays in memory and no file is written. A folder: the result
        store of ``uqmob run --out`` (runs already there are reused; ``summary.json`` and, unless
        ``report=False``, ``report.md`` are written), which :func:`open_results` reopens.
    executor
        ``"serial"``, ``"process"`` or ``"dask"`` (started here and closed at the end), or an
        :class:`~uqmob.executors.Executor` you made (left open).
    workers, scheduler
        Worker processes, and the address of a running Dask scheduler (as ``uqmob run``).
    batch_size
        Runs per batch (default: automatic, the same on every executor).
    progress
        An object told about every finished batch (see :class:`uqmob.runner.Progress`).
    report
        Write ``report.md`` with its figures (only with ``out``).
    **options
        Further keyword arguments of :func:`uqmob.runner.run_study`.

    Raises
    ------
    StudyError, UserInputError
        An invalid study or argument.
    SimulationError
        A method failed (the others still finished; with ``out``, they are stored).
    """
    from uqmob.runner import run_study

    study = load_study(study)
    if out is not None and Path(out).exists() and not Path(out).is_dir():
        raise UserInputError(f"run: out = {str(out)!r} exists and is not a folder; give a folder (created)")
    if isinstance(executor, Executor):
        if workers is not None or scheduler is not None:
            raise UserInputError(
                "run: workers= and scheduler= make a new executor; the executor given has its own "
                f"({executor.describe()})"
            )
        study_run = run_study(
            study, out, executor, batch_size=batch_size, progress=progress, report=report, **options
        )
        return _results(study_run)
    if not isinstance(executor, str):
        raise UserInputError(
            f"run: executor = {executor!r}: give 'serial', 'process', 'dask' or an uqmob.executors.Executor"
        )
    with make_executor(executor, workers, scheduler) as made:
        study_run = run_study(
            study, out, made, batch_size=batch_size, progress=progress, report=report, **options
        )
    return _results(study_run)


def _results(study_run: Any) -> Any:
    """A :class:`StudyResults`; for a study with ``[[scenarios]]``, the
    :class:`uqmob.routes_run.RoutesRun` (each route's run and the ranking)."""
    from uqmob.routes_run import RoutesRun

    return study_run if isinstance(study_run, RoutesRun) else StudyResults(study_run)


def open_results(out: str | Path) -> StudyResults:
    """The results of a study stored by :func:`run` (with ``out``) or ``uqmob run --out``.

    The study is rebuilt from the text stored with the runs and every method is refitted from its
    stored design and runs, so no backend is needed and the numbers are those of the run.
    """
    from uqmob.runner import load_study_run

    return StudyResults(load_study_run(out))
