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
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from uqmob.backend import Backend
from uqmob.contract import is_snake_case
from uqmob.errors import StudyError, UserInputError, did_you_mean, toml_key, unknown_name_message
from uqmob.study.analysis_outputs import analysis_output_problems
from uqmob.study.bounds import bounds_problems
from uqmob.study.problems import short_repr, validation_problems
from uqmob.study.schema import AnalysisSection, MethodSection, StudyFile, StudySection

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
    #: Problems too small to refuse the study (a distribution with a little mass outside its
    #: parameter's valid range): ``uqmob validate`` prints them, the report shows them on top.
    warnings: tuple[str, ...] = ()
    #: The ``[[hazards]]`` entries (:class:`uqmob.hazards.spec.HazardSpec`), in file order.
    hazards: tuple[Any, ...] = ()
    #: The ``[correlation]`` matrix of the Gaussian copula over ``parameters`` (in their order), or None.
    correlation: tuple[tuple[float, ...], ...] | None = None
    #: The ``[[scenarios]]`` routes (:class:`uqmob.hazards.routes.Route`), in file order; () without.
    routes: tuple[Any, ...] = ()
    #: Each route as a validated study of its own, by route name (run by :mod:`uqmob.routes_run`).
    route_studies: Mapping[str, Any] = field(default_factory=dict)
    #: The ``[parameters_from_samples]`` draws (:class:`uqmob.sampled_inputs.SampledInputs`), or None.
    samples: Any = None
    #: The random-field parameters (:mod:`uqmob.study.fields_hook`): NAME -> ``n_modes``,
    #: ``variance_captured``, ``kernel``, ``correlation_length_m``, ``eigen_solver``, ``describe``, ...
    #: In ``parameters`` each NAME is replaced by its modes; ``scenario["fields"]`` holds the tables.
    fields: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    def make_backend(self) -> Backend:
        """Construct the backend from the ``[backend]`` options."""
        from uqmob.registry import load_backend

        return load_backend(self.backend, self.backend_options)

    def parameter_space(self) -> Any:
        """The :class:`uqmob.parameters.ParameterSpace` of ``[parameters]`` (a
        :class:`uqmob.dependence.CorrelatedParameterSpace` when the study has ``[correlation]``)."""
        from uqmob.parameters import ParameterSpace

        correlation = None if self.correlation is None else np.array(self.correlation)
        space = (
            ParameterSpace.from_mapping(self.parameters, where=str(self.source), table="parameters")
            if self.parameters
            else None
        )
        if self.samples is not None:  # inputs given as draws: a copula over both groups
            from uqmob.sampled_inputs import SampledParameterSpace

            return SampledParameterSpace.build(space, correlation, self.samples)
        if space is None:
            from uqmob.errors import ParameterError

            raise ParameterError(f"{self.source}: [parameters_from_samples]: its file could not be read")
        if correlation is None:
            return space
        from uqmob.dependence import CorrelatedParameterSpace

        return CorrelatedParameterSpace(space.parameters, correlation)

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
    raw_hazards = raw.pop("hazards", None)  # [[hazards]]: parsed and checked by uqmob.hazards.spec
    raw_correlation = raw.pop("correlation", None)  # [correlation]: checked by uqmob.dependence
    raw_scenarios = raw.pop("scenarios", None)  # [[scenarios]]: routes, checked as studies below
    from uqmob.sampled_inputs import TABLE as SAMPLES_TABLE

    raw_samples = raw.pop(SAMPLES_TABLE, None)  # inputs given as draws: uqmob.sampled_inputs
    problems: list[str] = []
    try:
        parsed = StudyFile.model_validate(raw)
        sections = _Sections(
            parsed.study,
            dict(parsed.backend),
            dict(parsed.scenario),
            {name: dict(d) for name, d in parsed.parameters.items()},
            list(enumerate(parsed.methods)),
            parsed.analysis,
        )
    except ValidationError as exc:
        # every section is checked on its own, so one bad table does not hide the others' problems
        found = validation_problems(exc, StudyFile, source)
        if raw_samples is not None:  # every input may come from the draws: [parameters] is optional
            found = [
                p
                for p in found
                if not p.startswith((f"{source}: [parameters]: missing", f"{source}: [parameters] = {{}}"))
            ]
        problems.extend(found)
        sections = _valid_sections(raw, exc)

    if sections.scenario is not None:
        sections.scenario.update(files_relative_to(sections.scenario, Path(base_dir)))
    resolved: dict[str, Any] = {}
    parameters = sections.parameters
    not_in_backend: set[str] = set()
    warnings: list[str] = []
    from uqmob.study.fields_hook import FIELDS_KEY, expand_modes, split_fields

    fields, field_problems = split_fields(parameters, source)  # [parameters.NAME] field = {...}
    problems.extend(field_problems)
    if sections.scenario is not None and FIELDS_KEY in sections.scenario:
        problems.append(
            f"{source}: [scenario].{FIELDS_KEY} = {short_repr(sections.scenario[FIELDS_KEY])}: reserved: "
            "uqmob fills it from the field parameters; declare a field as [parameters.NAME] field = {...}"
        )
        del sections.scenario[FIELDS_KEY]
    declared: dict[str, Any] = {}
    # A bad [study] key (a misspelt seed, say) must not hide the scenario's and parameters'
    # problems: the backend is checked whenever [study].backend itself is a name.
    raw_study = raw.get("study")
    backend_name = (
        sections.study.backend
        if sections.study is not None
        else raw_study.get("backend")
        if isinstance(raw_study, Mapping)
        else None
    )
    if check_backend and isinstance(backend_name, str) and sections.backend is not None:
        resolved = _check_backend(
            backend_name, sections.backend, sections.scenario or {}, parameters, source,
            problems, not_in_backend, sections.analysis, warnings, fields, declared,
        )  # fmt: skip
    elif fields.tables and isinstance(backend_name, str) and sections.backend is not None:
        _stored_fields(backend_name, sections.backend, sections.scenario or {}, parameters, fields, source)
    samples = None
    if raw_samples is not None:
        samples = _samples(
            raw_samples, source, Path(base_dir), check_files, declared, parameters, backend_name,
            problems, check_backend,
        )  # fmt: skip
        if samples is not None:
            from uqmob.sampled_inputs import copula_problems

            problems.extend(copula_problems(samples, source))
            problems.extend(_rows_enough(samples, sections.methods, source))
        if samples is not None and check_backend and declared:
            from uqmob.sampled_inputs import range_problems

            only_rows = all(m.kind == "monte-carlo" for _, m in sections.methods)
            errors, small = range_problems(samples, declared, str(backend_name), source, only_rows)
            problems.extend(errors)
            warnings.extend(small)
    sampled_names = list(samples.names) if samples is not None else _sample_names(raw_samples)
    expanded = expand_modes(parameters, fields)  # a field's NAME replaced by its KL modes
    # A name the backend lacks is reported with its suggestion; its definition is still checked,
    # unless the name is not even snake_case (one problem is enough for "friction angle").
    checkable = {k: v for k, v in expanded.items() if k not in not_in_backend or is_snake_case(k)}
    # the drawn inputs enter the methods' checks as standard normals (their standard variables)
    checkable.update({n: dict(_STANDARD_NORMAL) for n in sampled_names if n not in checkable})
    problems.extend(_check_uq(sections.methods, checkable, source))
    analysis = (
        _check_analysis(sections.analysis, Path(base_dir), source, problems, check_files)
        if sections.analysis is not None
        else Analysis()
    )
    from uqmob.hazards.spec import study_hazard_problems

    hazards, hazard_problems = study_hazard_problems(
        raw_hazards, source, backend_name if check_backend else None, sections.backend, sections.scenario,
        sections.analysis.outputs if sections.analysis is not None else None,
    )  # fmt: skip
    problems.extend(hazard_problems)
    correlation = _correlation(raw_correlation, parameters, source, problems, fields.tables, expanded)
    if isinstance(raw.get("calibration"), Mapping) and raw["calibration"]:  # for `uqmob calibrate`
        from uqmob.calibration.settings import calibration_problems

        problems.extend(calibration_problems(raw["calibration"], source))
    route_studies: dict[str, Study] = {}
    if raw_scenarios is not None:  # each route is checked as the study it stands for (uqmob.hazards.routes)
        from uqmob.hazards.routes import route_problems

        routes, route_studies = route_problems(
            text, raw_scenarios, source, problems,
            lambda route_text, where: parse_study(
                route_text, where, base_dir, check_backend=check_backend, check_files=check_files
            ),
        )  # fmt: skip
    else:
        routes = ()
    if problems:
        raise StudyError(problems)
    assert sections.study is not None and sections.backend is not None and sections.scenario is not None
    scenario = sections.scenario
    if fields.scenario:  # the backend rebuilds each field from these (uqmob.study.fields_hook)
        scenario = {**scenario, FIELDS_KEY: fields.scenario}
        resolved = {**resolved, FIELDS_KEY: fields.scenario} if resolved else resolved
    return Study(
        name=sections.study.name,
        backend=sections.study.backend,
        seed=sections.study.seed,
        backend_options=sections.backend,
        scenario=scenario,
        parameters=expanded,
        methods=tuple(m for _, m in sections.methods),
        analysis=analysis,
        text=text,
        source=source,
        description=sections.study.description,
        resolved_scenario=resolved,
        warnings=tuple(warnings),
        hazards=hazards,
        correlation=correlation,
        routes=routes,
        route_studies=route_studies,
        samples=samples,
        fields={name: dict(d) for name, d in fields.described.items()},
    )


_STANDARD_NORMAL = {"distribution": "normal", "mean": 0.0, "std": 1.0}


def _sample_names(table: Any) -> list[str]:
    names = table.get("parameters") if isinstance(table, Mapping) else None
    return [n for n in names if isinstance(n, str) and is_snake_case(n)] if isinstance(names, list) else []


def _samples(
    table: Any,
    source: str,
    base_dir: Path,
    check_files: bool,
    declared: Mapping[str, Any],
    parameters: Mapping[str, Any],
    backend_name: Any,
    problems: list[str],
    check_backend: bool,
) -> Any:
    """The checked ``[parameters_from_samples]`` (:mod:`uqmob.sampled_inputs`); problems appended."""
    from uqmob.sampled_inputs import backend_problems, samples_problems, with_units

    samples, found = samples_problems(table, source, base_dir, read_file=check_files)
    problems.extend(found)
    if check_backend and declared:
        more, units = backend_problems(table, samples, declared, parameters, str(backend_name), source)
        problems.extend(more)
        if samples is not None:
            samples = with_units(samples, units)
    elif isinstance(table, Mapping):
        names = table.get("parameters")
        for n in names if isinstance(names, list) else []:
            if n in parameters:
                problems.append(
                    f"{source}: [parameters_from_samples].parameters: {n!r} is also in [parameters]"
                )
    return samples


def field_bounds_problems(
    source: str, backend: str, name: str, table: Mapping[str, Any], info: Any
) -> list[str]:
    """A random field's values at any point follow its declared normal (or lognormal): the same
    limit on the probability outside the parameter's valid range as for a scalar parameter.

    Examples
    --------
    >>> from uqmob.backend import ParameterInfo
    >>> info = ParameterInfo("friction_angle", "deg", 35.0, "phi", lower=0.0, upper=90.0)
    >>> table = {"field": {"mean": 30.0, "std": 40.0, "correlation_length_m": 5.0}}
    >>> print(field_bounds_problems("s.toml", "numpy-rover", "friction_angle", table, info)[0])
    ... # doctest: +NORMALIZE_WHITESPACE
    s.toml: [parameters.friction_angle].field: a normal field of mean 30 and std 40 puts 22.7 % of
    its values below 0 and 6.68 % above 90, outside the valid range [0, 90] of numpy-rover's
    friction_angle (at most 0.1 % allowed: runs over those points would fail or be wrong); a
    smaller std, or distribution = "lognormal" for a positive field
    """
    from uqmob.fields.random_field import parse_field
    from uqmob.parameters import UncertainParameter
    from uqmob.study.bounds import MAX_MASS_OUTSIDE, mass_outside

    if not getattr(info, "bounded", False):
        return []
    try:
        spec = parse_field(name, table["field"])
    except (UserInputError, TypeError, KeyError):  # its own problems are reported elsewhere
        return []
    marginal = UncertainParameter(name, spec.distribution, {"mean": spec.mean, "std": spec.std})
    below, above = mass_outside(marginal, info)
    if below + above <= MAX_MASS_OUTSIDE:
        return []
    parts = [f"{100 * below:.3g} % of its values below {info.lower:g}"] if below > 0 else []
    parts += [f"{100 * above:.3g} % above {info.upper:g}"] if above > 0 else []
    low = "-inf" if info.lower is None else f"{info.lower:g}"
    high = "inf" if info.upper is None else f"{info.upper:g}"
    return [
        f"{source}: [parameters.{toml_key(name)}].field: a {spec.distribution} field of mean {spec.mean:g} "
        f"and std {spec.std:g} puts {' and '.join(parts)}, outside the valid range [{low}, {high}] of "
        f"{backend}'s {name} (at most {100 * MAX_MASS_OUTSIDE:g} % allowed: runs over those points would "
        'fail or be wrong); a smaller std, or distribution = "lognormal" for a positive field'
    ]


def _rows_enough(samples: Any, methods: Sequence[tuple[int, Any]], source: str) -> list[str]:
    """A Monte Carlo over inputs given as draws may ask at most as many runs as there are rows.

    It runs the rows themselves, without replacement: more runs would repeat rows, and its
    standard errors, which assume independent draws, would come out too small.
    """
    rows = samples.n_draws
    problems = []
    for i, method in methods:
        asked = method.settings().get("samples")
        if method.kind == "monte-carlo" and isinstance(asked, int) and asked > rows:
            problems.append(
                f"{source}: methods[{i}] (name {method.name!r}).samples = {asked}: a Monte Carlo over "
                f"[parameters_from_samples] runs the file's rows without replacement: at most {rows} "
                "(its standard errors assume independent draws); give more draws or fewer samples"
            )
    return problems


def _stored_fields(
    backend_name: str,
    options: Mapping[str, Any],
    scenario: Mapping[str, Any],
    parameters: Mapping[str, Any],
    fields: Any,
    source: str,
) -> None:
    """A stored study's fields rebuilt on its backend's grid, when that backend is still installed."""
    from uqmob.study.fields_hook import build_fields

    try:
        from uqmob.registry import load_backend

        backend = load_backend(backend_name, dict(options))
        resolver = getattr(backend, "resolve_scenario", None)
        resolved = dict(resolver(dict(scenario))) if resolver else dict(scenario)
    except Exception:  # the backend is gone or changed: the study is read without its fields' modes
        return
    units = {n: str(d.get("units", "")) for n, d in parameters.items()}
    build_fields(fields, backend, backend_name, resolved, units, source, None)


def _correlation(
    table: Any,
    parameters: Mapping[str, Any],
    source: str,
    problems: list[str],
    field_names: Mapping[str, Any] | None = None,
    expanded: Mapping[str, Any] | None = None,
) -> tuple[tuple[float, ...], ...] | None:
    """The ``[correlation]`` matrix over ``parameters`` (None without one); its problems appended.

    Random-field parameters (``field_names``) take no part: their modes are independent. The
    matrix returned is over ``expanded`` (the parameters with each field replaced by its modes).
    """
    if table is None:
        return None
    if not isinstance(table, Mapping):
        problems.append(f"{source}: [correlation]: must be a table with pairs = [...] or matrix = [[...]]")
        return None
    from uqmob.dependence import correlation_matrix

    field_names = field_names or {}
    scalars = [n for n in parameters if n not in field_names]
    for k, entry in enumerate(table.get("pairs", []) if isinstance(table.get("pairs"), list) else []):
        pair = entry.get("pair") if isinstance(entry, Mapping) else None
        for n in pair if isinstance(pair, list) else []:
            if n in field_names:
                problems.append(
                    f"{source}: [correlation].pairs[{k}].pair: {n!r} is a random field (its KL modes are "
                    "independent standard normals): correlate scalar parameters only"
                )
                return None
    matrix, found = correlation_matrix(table, scalars, source)
    problems.extend(found)
    if matrix is None:
        return None
    names = list(expanded) if expanded is not None else scalars
    if names != scalars:  # embed: every mode independent of everything
        full = np.eye(len(names))
        index = [names.index(n) for n in scalars]
        full[np.ix_(index, index)] = matrix
        matrix = full
    return tuple(tuple(float(v) for v in row) for row in matrix)


@dataclass
class _Sections:
    """The sections of a study file that are structurally valid (None: invalid or missing)."""

    study: StudySection | None
    backend: dict[str, Any] | None
    scenario: dict[str, Any] | None
    parameters: dict[str, dict[str, Any]]
    methods: list[tuple[int, MethodSection]]
    analysis: AnalysisSection | None


def _valid_sections(raw: Mapping[str, Any], error: ValidationError) -> _Sections:
    """Each section of ``raw`` that validates on its own; the problems are already reported."""
    locations = [tuple(e["loc"]) for e in error.errors() if e["loc"]]
    bad = {str(loc[0]) for loc in locations}
    bad_methods = {loc[1] for loc in locations if loc[0] == "methods" and len(loc) > 1}

    def table(name: str) -> dict[str, Any] | None:
        value = raw.get(name, {})
        return dict(value) if name not in bad and isinstance(value, Mapping) else None

    raw_parameters = raw.get("parameters", {})
    parameters = (
        {str(k): dict(v) for k, v in raw_parameters.items() if isinstance(v, Mapping)}
        if isinstance(raw_parameters, Mapping)
        else {}
    )
    raw_methods = raw.get("methods", [])
    methods = []
    if isinstance(raw_methods, list):
        for i, method in enumerate(raw_methods):
            if i not in bad_methods and not ("methods" in bad and not bad_methods):
                methods.append((i, MethodSection.model_validate(method)))
    return _Sections(
        study=StudySection.model_validate(raw["study"]) if "study" not in bad else None,
        backend=table("backend"),
        scenario=table("scenario"),
        parameters=parameters,
        methods=methods,
        analysis=AnalysisSection.model_validate(raw.get("analysis", {})) if "analysis" not in bad else None,
    )


def _check_backend(
    name: str,
    options: dict[str, Any],
    scenario: dict[str, Any],
    parameters: dict[str, dict[str, Any]],
    source: str,
    problems: list[str],
    not_in_backend: set[str],
    analysis: AnalysisSection | None = None,
    warnings: list[str] | None = None,
    fields: Any = None,
    declared_out: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Backend-dependent checks; fills in parameter units from the backend. Returns the resolved scenario.

    ``fields`` (:class:`uqmob.study.fields_hook.FieldDeclarations`) are built on the backend's grid;
    ``declared_out`` receives the backend's parameters.

    The names in ``parameters`` that the backend does not declare are added to ``not_in_backend``.
    ``analysis``'s outputs and wheel are checked against the backend's ``output_template``, if it
    offers one (see :mod:`uqmob.backend`) and the scenario is valid. A distribution that puts
    probability outside its parameter's declared range is a problem above
    :data:`~uqmob.study.bounds.MAX_MASS_OUTSIDE`, else a line of ``warnings``.
    """
    from uqmob.registry import backend_names, get_backend_class, option_problems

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
    option_lines = option_problems(cls, options)
    problems.extend(f"{source}: {line}" for line in option_lines)
    # the options not named by those lines (a misspelt key must not hide a bad terrain model)
    accepted = {
        k: v
        for k, v in options.items()
        if not any(line.startswith(f"[backend].{k} ") for line in option_lines)
    }
    backend = None
    if not any(line.endswith("the backend needs this option") for line in option_lines):
        try:
            backend = cls(**accepted)
        except (UserInputError, ValueError, TypeError) as exc:
            problems.append(f"{source}: {backend_option_problem(name, str(exc))}")
    if backend is None:
        # A bad option must not hide the scenario's and parameters' problems: check those
        # against the backend with its default options (which it needs to be usable at all).
        try:
            backend = cls()
        except Exception:  # a backend without defaults, or with a broken one: nothing more to check
            return {}

    keys = backend.scenario_keys()
    unknown = [k for k in scenario if k not in keys]
    for key in unknown:
        problems.append(
            f"{source}: [scenario].{key} = {short_repr(scenario[key])}: "
            + unknown_name_message("scenario key", key, keys)
        )
    resolved: dict[str, Any] = {}
    known = {k: v for k, v in scenario.items() if k in keys}
    resolver = getattr(backend, "resolve_scenario", None)
    scenario_ok = not unknown
    try:
        # the known keys alone, so bad values are reported together with unknown keys
        resolved = dict(resolver(known)) if resolver else known
    except (UserInputError, ValueError, TypeError) as exc:
        scenario_ok = False
        problems.extend(
            f"{source}: {problem}" for line in str(exc).splitlines() for problem in scenario_problems(line)
        )
    try:
        # nominal values may depend on the scenario (its soil, its vehicle): asked with the known
        # keys' values even beside an unknown key, so a bad soil is reported with a misspelt key
        declared = backend.parameters(resolved)
    except (UserInputError, ValueError, TypeError) as exc:
        problems.extend(f"{source}: {problem}" for problem in scenario_problems(str(exc)))
        scenario_ok = False
        try:  # the parameters are still checked, against the defaults
            declared = backend.parameters(None)
        except (UserInputError, ValueError, TypeError):
            return resolved
    template = getattr(backend, "output_template", None)
    if analysis is not None and callable(template) and scenario_ok:
        try:
            outputs = template(known)
        except (UserInputError, ValueError, TypeError) as exc:  # a check the steps above did not make
            problems.extend(f"{source}: {problem}" for problem in scenario_problems(str(exc)))
        else:
            problems.extend(analysis_output_problems(source, name, analysis, outputs))
    for pname, definition in parameters.items():
        if pname not in declared:
            not_in_backend.add(pname)
            problems.append(
                f"{source}: [parameters.{toml_key(pname)}]: backend {name!r} has no parameter {pname!r}"
                f"{did_you_mean(pname, declared)}; parameters: {', '.join(sorted(declared))}"
            )
        elif "units" not in definition:
            definition["units"] = declared[pname].units
        elif isinstance(definition["units"], str) and definition["units"] != declared[pname].units:
            problems.append(
                f"{source}: [parameters.{toml_key(pname)}].units = {definition['units']!r}: backend {name!r} "
                f"takes {pname} in {declared[pname].units!r}"
            )
        if pname in declared and not (fields is not None and pname in fields.tables):
            errors, small = bounds_problems(source, name, definition, declared[pname])
            problems.extend(errors)
            if warnings is not None:
                warnings.extend(small)
        elif pname in declared and fields is not None:
            problems.extend(field_bounds_problems(source, name, pname, fields.tables[pname], declared[pname]))
    if declared_out is not None:
        declared_out.update(declared)
    if fields is not None and fields.tables:
        from uqmob.study.fields_hook import build_fields

        units = {n: str(parameters[n].get("units", "")) for n in fields.tables if n in declared}
        build_fields(fields, backend, name, resolved, units, source, problems, grid=scenario_ok)
    return resolved


#: The most runs one method may ask for: more is a typo (or needs more memory than any machine).
MAX_SAMPLES = 10_000_000
_PLACEHOLDER = {"distribution": "uniform", "lower": 0.0, "upper": 1.0}


def _check_uq(
    methods: list[tuple[int, MethodSection]], parameters: dict[str, dict[str, Any]], source: str
) -> list[str]:
    """Distributions and method settings, checked by the UQ layer itself.

    The methods are checked against the space of the parameters that are valid (placeholders
    of the same names when none is), so a bad distribution does not hide a bad method setting.
    """
    from uqmob.methods import make_method
    from uqmob.parameters import ParameterSpace

    problems: list[str] = []
    where = str(source)
    try:
        # no parameters at all is a structure problem, reported already
        space = ParameterSpace.from_mapping(
            parameters or {"placeholder": _PLACEHOLDER}, where=where, table="parameters"
        )
    except UserInputError as exc:
        problems.extend(str(exc).splitlines())
        valid = {}
        for name, definition in parameters.items():
            try:
                ParameterSpace.from_mapping({name: definition}, where=where, table="parameters")
            except UserInputError:
                continue
            valid[name] = definition
        names = [n for n in parameters if is_snake_case(n)] or ["placeholder"]
        stand_in = valid or {n: _PLACEHOLDER for n in names}
        try:
            space = ParameterSpace.from_mapping(stand_in)
        except UserInputError:
            return problems
    seen: dict[str, int] = {}
    for i, method in methods:
        where = f"{source}: methods[{i}] (name {method.name!r})"
        if method.name in seen:
            problems.append(f"{where}.name: duplicate; methods[{seen[method.name]}] has the same name")
        seen.setdefault(method.name, i)
        samples = method.settings().get("samples")
        if isinstance(samples, int) and not isinstance(samples, bool) and samples > MAX_SAMPLES:
            problems.append(
                f"{source}: methods[{i}].samples = {samples}: at most {MAX_SAMPLES} runs per method"
            )
            continue
        try:
            made = make_method(method.kind, space, **method.settings())
        except UserInputError as exc:
            problems.extend(f"{where}: {line}" for line in str(exc).splitlines())
            continue
        problems.extend(f"{where}: {line}" for line in _srsm_size_problems(made))
    return problems


def _srsm_size_problems(method: Any) -> list[str]:
    """The SRSM design's candidate grid is too large to enumerate (many inputs: a random field's modes).

    Its first grid has at least ``order + 1`` nodes per input, so ``(order + 1)^d`` above
    :data:`uqmob.designs.MAX_SRSM_CANDIDATES` fails when the design is drawn; said here instead.
    """
    from uqmob.designs import MAX_SRSM_CANDIDATES

    settings = getattr(method, "settings", {})
    if method.kind != "pce" or settings.get("design") != "srsm":
        return []
    d, order = method.space.dimension, int(settings["order"])
    if (order + 1) ** d <= MAX_SRSM_CANDIDATES:
        return []
    return [
        f"design = 'srsm' (the default): its candidate grid for {d} parameters at order {order} has more "
        f"than {MAX_SRSM_CANDIDATES} points; set design = 'sobol' or 'latin-hypercube' (a random field's KL "
        "modes count as parameters; with many of them a sparse fit, fit = 'lars', needs fewer runs)"
    ]


def _check_analysis(
    spec: AnalysisSection, base_dir: Path, source: str, problems: list[str], check_files: bool = True
) -> Analysis:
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
    """Why ``path`` is not a usable trajectory CSV (``""`` when it is); see :func:`read_measured_path`."""
    try:
        read_measured_path(path)
    except UserInputError as exc:
        return str(exc)
    return ""


def read_measured_path(path: Path) -> Any:
    """The measured trajectory at ``path`` as a :class:`pandas.DataFrame`, checked in full.

    The CSV has a header row with at least the columns ``x`` and ``y`` (metres) and optionally
    ``time`` (seconds), then at least one row; every ``x``, ``y`` (and ``time``) is a finite
    number and ``time``, when given, increases.

    Raises
    ------
    UserInputError
        Saying what is wrong, e.g. ``row 3: x = 'abc' is not a number``.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "path.csv"
    >>> _ = p.write_text("time, x, y\\n0, 0.0, 0.0\\n1, 0.5, x\\n")
    >>> read_measured_path(p)
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: row 2: y = 'x' is not a finite number
    """
    import numpy as np
    import pandas as pd

    if path.is_dir():
        raise UserInputError(f"is a folder, not a CSV file ({path})")
    if not path.is_file():
        raise UserInputError(f"no such file ({path})")
    try:
        table = pd.read_csv(path, skipinitialspace=True, dtype=str, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise UserInputError(
            f"the file is empty; needed: a header x, y (optional time) and rows ({path})"
        ) from None
    except (OSError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise UserInputError(f"cannot read it as a CSV file: {exc}") from exc
    table.columns = [str(c).strip() for c in table.columns]
    columns = list(table.columns)
    missing = [c for c in MEASURED_COLUMNS if c not in columns]
    if missing:
        hint = "".join(did_you_mean(m, columns) for m in missing)
        raise UserInputError(
            f"the header {columns} lacks column(s) {', '.join(missing)}{hint}; needed: x, y (optional time)"
        )
    if table.empty:
        raise UserInputError("the file has a header but no rows; needed: at least one point")
    wanted = [c for c in ("time", *MEASURED_COLUMNS) if c in columns]
    for column in wanted:
        values = pd.to_numeric(table[column].str.strip(), errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            row = int(bad[0])
            raise UserInputError(
                f"row {row + 1}: {column} = {table[column].iloc[row]!r} is not a finite number"
            )
        table[column] = values
    if "time" in columns and np.any(np.diff(table["time"].to_numpy()) <= 0):
        row = int(np.flatnonzero(np.diff(table["time"].to_numpy()) <= 0)[0]) + 2
        raise UserInputError(f"row {row}: time does not increase")
    return table[wanted]


def files_relative_to(scenario: Mapping[str, Any], base_dir: Path) -> dict[str, Any]:
    """The scenario with every relative ``file = "..."`` (at any depth of tables) taken from ``base_dir``.

    Backends read files named in scenario tables (a terrain's heightmap, a soil map); the study file
    names them relative to its own folder, as ``[analysis].measured_path`` is.

    Examples
    --------
    >>> files_relative_to({"terrain": {"type": "heightmap", "file": "dem.nc"}, "soil": "x"}, Path("/s"))
    {'terrain': {'type': 'heightmap', 'file': '/s/dem.nc'}, 'soil': 'x'}
    """

    def resolve(value: Any) -> Any:
        if not isinstance(value, Mapping):
            return value
        out = {k: resolve(v) for k, v in value.items()}
        file = out.get("file")
        if isinstance(file, str) and file and not Path(file).expanduser().is_absolute():
            out["file"] = str(base_dir / file)
        return out

    return {key: resolve(value) for key, value in scenario.items()}


def scenario_problems(message: str) -> list[str]:
    """A backend's complaint about scenario values, one key path per problem.

    Backends word them ``"scenario <key> = <value>: <why>"``, several joined by ``"; "``; each
    becomes ``"[scenario].<key> = <value>: <why>"``. Anything else is kept, under ``[scenario]``.

    Examples
    --------
    >>> scenario_problems("scenario slope_deg = 90.0: must be a number in [0, 45]")
    ['[scenario].slope_deg = 90.0: must be a number in [0, 45]']
    >>> for line in scenario_problems(
    ...     "scenario soil = 'sand': unknown preset; allowed: a, b; scenario dt_s = 0: must be > 0"):
    ...     print(line)
    [scenario].soil = 'sand': unknown preset; allowed: a, b
    [scenario].dt_s = 0: must be > 0
    >>> for line in scenario_problems(
    ...     "scenario drive[0].duration_s = -1: must be positive; scenario terrain.file: missing"):
    ...     print(line)
    [scenario].drive[0].duration_s = -1: must be positive
    [scenario].terrain.file: missing
    >>> scenario_problems("numpy-rover: unknown scenario key 'slope'")
    ["[scenario]: numpy-rover: unknown scenario key 'slope'"]
    """
    key = r"scenario [\w.\[\]]+(?: = |: )"  # a key path: terrain.file, drive[0].duration_s
    parts = re.split(f"; (?={key})", message)
    if not all(re.match(key, part) for part in parts):
        return [f"[scenario]: {message}"]
    return ["[scenario]." + part.removeprefix("scenario ") for part in parts]


def backend_option_problem(backend: str, message: str) -> str:
    """A backend's own complaint about its options, worded with the study's key path.

    Backends word a bad option as ``"<backend> option <key> = <value>: <why>"`` (or
    ``"<backend> option <key>: <why>"``); that becomes ``"[backend].<key> = <value>: <why>"``, like
    the other study problems. An option that is itself a table of options for a component (a
    terrain model, say) may carry that component's complaint in the same form, ``"<component>
    option <inner> = <value>: <why>"`` or ``"unknown <component> option '<inner>'..."``: that
    becomes ``"[backend.<key>].<inner> ..."``. Anything else is kept, under ``[backend]``.

    Examples
    --------
    >>> backend_option_problem("numpy-rover", "numpy-rover option gravity = -1.0: must be a positive number")
    '[backend].gravity = -1.0: must be a positive number'
    >>> backend_option_problem(
    ...     "numpy-rover", "numpy-rover option terrain_options: wheel option nodes = 0: must be >= 1")
    '[backend.terrain_options].nodes = 0: must be >= 1'
    >>> backend_option_problem(
    ...     "numpy-rover", "numpy-rover option terrain_options: unknown wheel option 'nods'; allowed: nodes")
    '[backend.terrain_options].nods: unknown wheel option; allowed: nodes'
    >>> backend_option_problem("numpy-rover", "something else went wrong")
    '[backend]: something else went wrong'
    """
    match = re.match(rf"{re.escape(backend)} option (\w+)( = |: )(.*)", message, flags=re.DOTALL)
    if not match:
        return f"[backend]: {message}"
    key, separator, rest = match.groups()
    if separator == ": ":
        inner = re.fullmatch(r"\S+ option (\w+)( = .*|: .*)", rest, flags=re.DOTALL)
        if inner:
            return f"[backend.{key}].{inner.group(1)}{inner.group(2)}"
        unknown = re.fullmatch(r"unknown (\S+) option '(\w+)'(.*)", rest, flags=re.DOTALL)
        if unknown and "unknown " not in unknown.group(3):  # one unknown name, not a list of them
            component, name, tail = unknown.groups()
            return f"[backend.{key}].{name}: unknown {component} option{tail}"
    return f"[backend].{key}{separator}{rest}"
