"""Load a study file and check everything that can be checked before running it.

:func:`load_study` reads TOML (never executes anything from the file), checks its structure
(:mod:`uqmob.study.schema`), then what depends on the backend and on the UQ layer: the backend
exists and accepts the ``[backend]`` options, it knows every ``[scenario]`` key and accepts the
values, every ``[parameters.NAME]`` is one of its parameters and is well defined, and every
``[[methods]]`` entry makes a valid method. All problems are collected into one
:class:`~uqmob.errors.StudyError`, one line each, naming the file and the key.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from uqmob.backend import Backend
from uqmob.contract import is_snake_case
from uqmob.errors import StudyError, UserInputError, did_you_mean, unknown_name_message
from uqmob.study.problems import short_repr, validation_problems
from uqmob.study.schema import MethodSection, StudyFile

MEASURED_COLUMNS = ("x", "y")


@dataclass(frozen=True)
class Analysis:
    """The validated ``[analysis]`` table."""

    ellipse_probabilities: tuple[float, ...] = (0.68, 0.95)
    outputs: tuple[str, ...] | None = None
    wheel: str | None = None
    measured_path: Path | None = None


@dataclass(frozen=True)
class Study:
    """A validated study: what to run, with which backend, and what to report.

    Build one with :func:`load_study` or :func:`parse_study`; ``text`` is the file's exact text
    (kept for provenance) and ``sha256`` its hash.
    """

    name: str
    backend: str
    seed: int
    backend_options: Mapping[str, Any]
    scenario: Mapping[str, Any]
    parameters: Mapping[str, Mapping[str, Any]]
    methods: tuple[MethodSection, ...]
    analysis: Analysis
    text: str
    source: str
    description: str = ""
    resolved_scenario: Mapping[str, Any] = field(default_factory=dict)

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    def make_backend(self) -> Backend:
        """Construct the backend from the ``[backend]`` options."""
        from uqmob.registry import load_backend

        return load_backend(self.backend, self.backend_options)

    def parameter_space(self) -> Any:
        """The :class:`uqmob.parameters.ParameterSpace` of ``[parameters]``."""
        from uqmob.parameters import ParameterSpace

        return ParameterSpace.from_mapping(self.parameters, where=f"{self.source}: [parameters]")

    def make_methods(self) -> dict[str, Any]:
        """Every ``[[methods]]`` entry as a :class:`uqmob.methods.Method`, by name, in file order."""
        from uqmob.methods import make_method

        space = self.parameter_space()
        return {m.name: make_method(m.kind, space, **m.settings()) for m in self.methods}


def load_study(path: str | Path, *, check_backend: bool = True) -> Study:
    """Read and validate the study file at ``path``.

    Parameters
    ----------
    path
        A TOML study file; ``[analysis].measured_path`` is relative to its folder.
    check_backend
        Also check what depends on the installed backend (its options, scenario keys and
        parameters). Off only to re-read a stored study whose backend may be gone.

    Raises
    ------
    StudyError
        Listing every problem, one line each.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "s.toml").write_text('''
    ... [study]
    ... name = "demo"
    ... backend = "ishigami"
    ... seed = 1
    ... [parameters.x1]
    ... distribution = "uniform"
    ... lower = -3.14
    ... upper = 3.14
    ... [[methods]]
    ... name = "mc"
    ... kind = "monte-carlo"
    ... samples = 10
    ... ''')
    >>> load_study(folder / "s.toml").methods[0].kind
    'monte-carlo'
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise StudyError([f"{path}: cannot read the study file: {exc.strerror or exc}"]) from exc
    return parse_study(text, source=str(path), base_dir=path.parent, check_backend=check_backend)


def parse_study(
    text: str,
    source: str = "<study>",
    base_dir: str | Path = ".",
    *,
    check_backend: bool = True,
    check_files: bool = True,
) -> Study:
    """Validate a study given as TOML text; see :func:`load_study`.

    ``check_files=False`` skips checking that ``[analysis].measured_path`` exists (for a study
    re-read from a store on another machine).

    Examples
    --------
    >>> parse_study('[study]\\nname = "s"\\nbackend = "ishigami"\\nseed = "one"\\n', "s.toml")
    Traceback (most recent call last):
    ...
    uqmob.errors.StudyError: s.toml: [study].seed = 'one': must be a valid integer
    s.toml: [parameters]: missing; required: a table
    s.toml: [methods]: missing; required: an array of tables
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError([f"{source}: not valid TOML: {exc}"]) from exc
    try:
        parsed = StudyFile.model_validate(raw)
    except ValidationError as exc:
        raise StudyError(validation_problems(exc, StudyFile, source)) from None

    problems: list[str] = []
    resolved: dict[str, Any] = {}
    parameters = {name: dict(d) for name, d in parsed.parameters.items()}
    if check_backend:
        resolved = _check_backend(parsed, parameters, source, problems)
    problems.extend(_check_uq(parsed, parameters, source))
    analysis = _check_analysis(parsed, Path(base_dir), source, problems, check_files)
    if problems:
        raise StudyError(problems)
    return Study(
        name=parsed.study.name,
        backend=parsed.study.backend,
        seed=parsed.study.seed,
        backend_options=dict(parsed.backend),
        scenario=dict(parsed.scenario),
        parameters=parameters,
        methods=tuple(parsed.methods),
        analysis=analysis,
        text=text,
        source=source,
        description=parsed.study.description,
        resolved_scenario=resolved,
    )


def _check_backend(
    parsed: StudyFile, parameters: dict[str, dict[str, Any]], source: str, problems: list[str]
) -> dict[str, Any]:
    """Backend-dependent checks; fills in parameter units from the backend. Returns the resolved scenario."""
    from uqmob.registry import backend_names, get_backend_class, option_problems

    name = parsed.study.backend
    installed = backend_names()
    if name not in installed:
        problems.append(
            f"{source}: [study].backend = {name!r}: " + unknown_name_message("backend", name, installed)
        )
        return {}
    try:
        cls = get_backend_class(name)
    except UserInputError as exc:
        problems.append(f"{source}: [study].backend = {name!r}: {exc}")
        return {}
    option_lines = option_problems(cls, parsed.backend)
    if option_lines:
        problems.extend(f"{source}: {line}" for line in option_lines)
        return {}
    try:
        backend = cls(**parsed.backend)
    except (UserInputError, ValueError, TypeError) as exc:
        problems.append(f"{source}: [backend]: {exc}")
        return {}

    keys = backend.scenario_keys()
    unknown = [k for k in parsed.scenario if k not in keys]
    for key in unknown:
        problems.append(
            f"{source}: [scenario].{key} = {short_repr(parsed.scenario[key])}: "
            + unknown_name_message("scenario key", key, keys)
        )
    resolved: dict[str, Any] = {}
    known = {k: v for k, v in parsed.scenario.items() if k in keys}
    resolver = getattr(backend, "resolve_scenario", None)
    try:
        # the known keys alone, so bad values are reported together with unknown keys
        resolved = dict(resolver(known)) if resolver else known
    except (UserInputError, ValueError, TypeError) as exc:
        problems.extend(f"{source}: [scenario]: {line}" for line in str(exc).splitlines())
    try:
        # nominal values may depend on the scenario; with a broken one, ask for the defaults
        declared = backend.parameters(resolved if resolved and not unknown else None)
    except (UserInputError, ValueError, TypeError) as exc:
        problems.append(f"{source}: [scenario]: {exc}")
        return resolved
    for pname, definition in parameters.items():
        if pname not in declared:
            problems.append(
                f"{source}: [parameters.{pname}]: backend {name!r} has no parameter {pname!r}"
                f"{did_you_mean(pname, declared)}; parameters: {', '.join(sorted(declared))}"
            )
        elif "units" not in definition:
            definition["units"] = declared[pname].units
        elif definition["units"] != declared[pname].units:
            problems.append(
                f"{source}: [parameters.{pname}].units = {definition['units']!r}: backend {name!r} "
                f"takes {pname} in {declared[pname].units!r}"
            )
    return resolved


def _check_uq(parsed: StudyFile, parameters: dict[str, dict[str, Any]], source: str) -> list[str]:
    """Distributions and method settings, checked by the UQ layer itself."""
    from uqmob.methods import make_method
    from uqmob.parameters import ParameterSpace

    problems = []
    try:
        space = ParameterSpace.from_mapping(parameters, where=f"{source}: [parameters]")
    except UserInputError as exc:
        return str(exc).splitlines()
    seen: dict[str, int] = {}
    for i, method in enumerate(parsed.methods):
        where = f"{source}: methods[{i}] (name {method.name!r})"
        if method.name in seen:
            problems.append(f"{where}.name: duplicate; methods[{seen[method.name]}] has the same name")
        seen.setdefault(method.name, i)
        try:
            make_method(method.kind, space, **method.settings())
        except UserInputError as exc:
            problems.extend(f"{where}: {line}" for line in str(exc).splitlines())
    return problems


def _check_analysis(
    parsed: StudyFile, base_dir: Path, source: str, problems: list[str], check_files: bool = True
) -> Analysis:
    spec = parsed.analysis
    for i, p in enumerate(spec.ellipse_probabilities):
        if not (math.isfinite(p) and 0.0 < p < 1.0):
            problems.append(
                f"{source}: [analysis].ellipse_probabilities[{i}] = {p!r}: must be a probability in (0, 1)"
            )
    if len(set(spec.ellipse_probabilities)) != len(spec.ellipse_probabilities):
        problems.append(
            f"{source}: [analysis].ellipse_probabilities = {spec.ellipse_probabilities!r}: "
            "values must be distinct"
        )
    for i, name in enumerate(spec.outputs or ()):
        if not is_snake_case(name):
            problems.append(f"{source}: [analysis].outputs[{i}] = {name!r}: output names are snake_case")
    if spec.outputs is not None and len(set(spec.outputs)) != len(spec.outputs):
        problems.append(f"{source}: [analysis].outputs = {spec.outputs!r}: names must be distinct")
    measured = None
    if spec.measured_path is not None:
        measured = (base_dir / spec.measured_path).resolve()
        problem = measured_path_problem(measured) if check_files else ""
        if problem:
            problems.append(f"{source}: [analysis].measured_path = {spec.measured_path!r}: {problem}")
    return Analysis(
        ellipse_probabilities=tuple(spec.ellipse_probabilities),
        outputs=tuple(spec.outputs) if spec.outputs is not None else None,
        wheel=spec.wheel,
        measured_path=measured,
    )


def measured_path_problem(path: Path) -> str:
    """Why ``path`` is not a usable trajectory CSV (``""`` when it is).

    The CSV has a header row with at least the columns ``x`` and ``y`` (metres) and optionally
    ``time`` (seconds).
    """
    if not path.is_file():
        return f"no such file ({path})"
    try:
        header = path.read_text(encoding="utf-8").splitlines()[0]
    except (OSError, UnicodeDecodeError, IndexError) as exc:
        return f"cannot read it as a CSV file: {exc}"
    columns = [c.strip() for c in header.split(",")]
    missing = [c for c in MEASURED_COLUMNS if c not in columns]
    if missing:
        hint = "".join(did_you_mean(m, columns) for m in missing)
        return (
            f"the header {columns} lacks column(s) {', '.join(missing)}{hint}; needed: x, y (optional time)"
        )
    return ""
