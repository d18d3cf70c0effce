"""What was simulated: the backend, its options, the scenario, the uncertain parameters and the methods.

Everything comes from the study stored with the results (the study file's text in every
``DIR/<method>.nc``). The values the backend fills in (its default options and scenario keys)
are not stored; they are asked of the installed backend, and the report says so when it is not
installed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from uqmob.parameters import DISTRIBUTIONS, OPTIONAL_KEYS
from uqmob.study import Study


def value_text(value: Any) -> str:
    """A study value written as in the TOML file (floats exactly, strings quoted).

    Examples
    --------
    >>> value_text(10.0), value_text("toyoura-sand"), value_text(True), value_text(None)
    ('10.0', '"toyoura-sand"', 'true', 'none')
    >>> value_text({"nodes": 6, "ramp": [0.5, "x"]})
    '{nodes = 6, ramp = [0.5, "x"]}'
    """
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string: quotes escaped
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {value_text(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    return str(value)


def assignments(mapping: Mapping[str, Any]) -> str:
    """``key = value, ...`` of a table, or ``(none)``.

    Examples
    --------
    >>> assignments({"soil": "toyoura-sand", "slope_deg": 10.0})
    'soil = "toyoura-sand", slope_deg = 10.0'
    >>> assignments({})
    '(none)'
    """
    return ", ".join(f"{k} = {value_text(v)}" for k, v in mapping.items()) or "(none)"


@dataclass(frozen=True)
class BackendSetup:
    """The options and scenario the backend really uses, defaults filled in.

    ``options`` and ``scenario`` are None when the installed backend could not tell them
    (``why`` says why): not installed, or it rejects the stored study.
    """

    options: dict[str, Any] | None
    scenario: dict[str, Any] | None
    why: str = ""


def backend_setup(study: Study) -> BackendSetup:
    """Ask the installed backend for its options and scenario in effect (as :mod:`uqmob.runner` does).

    Examples
    --------
    >>> from uqmob.study import parse_study
    >>> text = '''
    ... [study]
    ... name = "s"
    ... backend = "ishigami"
    ... seed = 1
    ... [scenario]
    ... a = 5.0
    ... [parameters.x1]
    ... distribution = "uniform"
    ... lower = 0.0
    ... upper = 1.0
    ... [[methods]]
    ... name = "mc"
    ... kind = "monte-carlo"
    ... samples = 10
    ... '''
    >>> backend_setup(parse_study(text, source="s.toml", check_backend=False)).scenario
    {'a': 5.0, 'b': 0.1, 'n_time': 5}
    """
    from uqmob.runner import options_and_scenario_in_effect

    try:
        options, scenario = options_and_scenario_in_effect(study, study.make_backend())
    # Only a description is at stake here: a plugin that is missing or raises anything at all
    # must not stop the report of results that are already computed.
    except Exception as exc:
        return BackendSetup(
            None, None, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        )
    return BackendSetup(options, scenario)


def filled_in(given: Mapping[str, Any], in_effect: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of ``in_effect`` the study did not give (or gave differently).

    Examples
    --------
    >>> filled_in({"a": 7.0}, {"a": 7.0, "b": 0.1})
    {'b': 0.1}
    """
    return {k: v for k, v in in_effect.items() if k not in given or given[k] != v}


def parameter_units(study_run: Any) -> dict[str, str]:
    """Each parameter's units: from the study, else from a stored design's ``attrs["units"]``."""
    units: dict[str, str] = {}
    for name, definition in study_run.study.parameters.items():
        if definition.get("units"):
            units[name] = str(definition["units"])
            continue
        for run in study_run.methods.values():
            if name in run.design and run.design[name].attrs.get("units"):
                units[name] = str(run.design[name].attrs["units"])
                break
    return units


def parameter_table(study_run: Any) -> pd.DataFrame:
    """One row per uncertain parameter: distribution, its numbers, units."""
    units = parameter_units(study_run)
    rows = []
    for name, definition in study_run.study.parameters.items():
        distribution = str(definition.get("distribution", ""))
        rows.append(
            {
                "parameter": name,
                "distribution": distribution,
                "numbers": numbers_text(definition),
                "units": units.get(name, ""),
            }
        )
    return pd.DataFrame(rows)


def method_table(study_run: Any) -> pd.DataFrame:
    """One row per method of the study: kind, runs, settings given and the defaults in effect."""
    rows = []
    for spec in study_run.study.methods:
        run = study_run.methods.get(spec.name)
        given = spec.settings()
        defaults = filled_in(given, run.result.settings) if run is not None else {}
        rows.append(
            {
                "method": spec.name,
                "kind": spec.kind,
                "runs": run.n_runs if run is not None else "not run",
                "settings": assignments(given),
                "defaults in effect": assignments(defaults) if run is not None else "",
            }
        )
    return pd.DataFrame(rows)


def numbers_text(definition: Mapping[str, Any]) -> str:
    """A parameter's distribution numbers, in the distribution's own order.

    Examples
    --------
    >>> numbers_text({"distribution": "uniform", "upper": 1.0, "lower": 0.0, "units": "m"})
    'lower = 0.0, upper = 1.0'
    """
    distribution = str(definition.get("distribution", ""))
    keys = DISTRIBUTIONS.get(distribution) or tuple(k for k in definition if k not in OPTIONAL_KEYS)
    return ", ".join(f"{k} = {value_text(definition[k])}" for k in keys if k in definition)


def parameter_text(definition: Mapping[str, Any], units: str = "") -> str:
    """One parameter's definition in one line.

    Examples
    --------
    >>> parameter_text({"distribution": "normal", "mean": 80.0, "std": 10.0}, "Pa")
    'normal(mean = 80.0, std = 10.0) [Pa]'
    """
    distribution = str(definition.get("distribution", ""))
    return f"{distribution}({numbers_text(definition)})" + (f" [{units}]" if units else "")


def setup_items(
    study_run: Any, setup: BackendSetup | None = None, methods: Sequence[str] | None = None
) -> dict[tuple[str, str], str]:
    """Everything that defines what a study simulated, flattened to ``{(what, key): value text}``.

    The backend name, its options and the scenario (those in effect when ``setup`` has them,
    else as given), every parameter's definition and every pair's correlation, the seed, and the
    kind and settings in effect
    (defaults filled in) of each method, or of those named in ``methods``.
    """
    from uqmob.methods import resolve_settings

    study = study_run.study
    options = setup.options if setup is not None and setup.options is not None else study.backend_options
    scenario = setup.scenario if setup is not None and setup.scenario is not None else study.scenario
    units = parameter_units(study_run)
    items: dict[tuple[str, str], str] = {("backend", ""): study.backend}
    items.update({("backend option", str(k)): value_text(v) for k, v in options.items()})
    items.update({("scenario", str(k)): value_text(v) for k, v in scenario.items()})
    for name, definition in study.parameters.items():
        items[("parameter", name)] = parameter_text(definition, units.get(name, ""))
    # the Gaussian copula's correlations ([correlation]; 0 for independent inputs), pair by pair
    names = list(study.parameters)
    matrix = getattr(study, "correlation", None)
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            rho = float(matrix[i][j]) if matrix is not None else 0.0
            items[("correlation", f"{a}, {names[j]}")] = f"{rho:.4g}"
    items[("seed", "")] = str(study.seed)
    for spec in study.methods:
        if methods is not None and spec.name not in methods:
            continue
        settings = resolve_settings(spec.kind, spec.settings())
        items[(f"method {spec.name}", "kind")] = spec.kind
        items.update({(f"method {spec.name}", str(k)): value_text(v) for k, v in settings.items()})
    return items


def study_lines(study_run: Any, setup: BackendSetup) -> list[str]:
    """The bullet lines of the report's Study section (backend, options, scenario)."""
    study = study_run.study
    lines = [f"- backend: `{study.backend}`; options as given: {assignments(study.backend_options)}"]
    if setup.options is not None:
        extra = filled_in(study.backend_options, setup.options)
        if extra:
            lines.append(f"- backend defaults in effect: {assignments(extra)}")
    lines.append(f"- scenario as given: {assignments(study.scenario)}")
    if setup.scenario is not None:
        extra = filled_in(study.scenario, setup.scenario)
        if extra:
            lines.append(f"- scenario defaults filled in by the backend: {assignments(extra)}")
    else:
        lines.append(
            f"- backend defaults not shown: the backend could not be asked here ({setup.why}); "
            "they are not stored with the results"
        )
    chosen = getattr(study_run, "chosen_scenario", None)
    if chosen:
        lines.append(
            f"- chosen by the backend before the runs (e.g. an automatic step): {assignments(chosen)}"
        )
    lines.append(
        f"- seed: {study.seed}; executor: {study_run.executor or 'unknown'}; study file: `{study.source}` "
        f"(sha256 `{study.sha256[:16]}...`)"
    )
    return lines
