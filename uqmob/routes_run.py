"""Run a study's ``[[scenarios]]`` routes and rank them: ``OUT/scenarios/NAME/`` and ``OUT/summary.json``.

Each route (:mod:`uqmob.hazards.routes`) is a complete study of its own, checked by the loader
(:attr:`uqmob.study.Study.route_studies`) and run by :func:`uqmob.runner.run_study` into
``OUT/scenarios/NAME/`` (its runs, netCDF files, summary and report: a folder ``uqmob report``
and :func:`uqmob.open_results` read like any other). The top-level ``OUT/summary.json`` holds
every route's summary under ``scenarios`` and the ``ranking``, safest route first
(:func:`uqmob.hazards.routes.rank_routes`); ``OUT/report.md`` ranks them and maps them
(:func:`uqmob.report.hazards_section.write_routes_report`).

Schema of ``OUT/summary.json`` with routes::

    {"study": str, "backend": str, "seed": int, "study_sha256": str,
     "warnings": ["route NAME: ..."],
     "scenarios": {NAME: {"overrides": {KEY: VALUE},      # the [scenario] keys the route sets
                          "out_dir": "scenarios/NAME",
                          ...the route's own summary.json: "methods" with their "hazards"...}},
     "ranking": [{"rank", "scenario", "method", "probability", "interval_95" (or "cov"),
                  "estimator", "hazards": {HAZARD: P}, "energy": {...}}],   # see rank_routes
     "errors": {NAME: str}}                                # routes whose run failed (if any)
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uqmob.errors import SimulationError, UserInputError
from uqmob.hazards.routes import RANKED_OUTPUTS, rank_routes
from uqmob.store import atomic_write_text
from uqmob.study import Study

SCENARIOS_DIR = "scenarios"
SUMMARY = "summary.json"
#: The quantiles of the 95 % range of each ranked output (time to goal, energy).
RANGE_95 = (0.025, 0.975)


@dataclass
class RoutesRun:
    """The routes of one study, each run as a study of its own (:class:`uqmob.runner.StudyRun`)."""

    study: Study
    out_dir: Path | None
    routes: dict[str, Any] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def ranking(self) -> list[dict[str, Any]]:
        """The routes, safest first (the ``ranking`` of ``summary.json``)."""
        return list(self.summary.get("ranking", []))


def route_dir(out: Path, name: str) -> Path:
    """The folder of route ``name`` under the study's folder ``out``."""
    return out / SCENARIOS_DIR / name


def output_ranges(study_run: Any) -> dict[str, dict[str, list[float]]]:
    """Per method, the final 95 % range (2.5 and 97.5 % quantiles) of each output in
    :data:`~uqmob.hazards.routes.RANKED_OUTPUTS` the route reports (a wheel output: its mean
    over wheels is not meaningful, so only outputs without a wheel dim are ranged)."""
    ranges: dict[str, dict[str, list[float]]] = {}
    for name, run in getattr(study_run, "methods", {}).items():
        wanted = [o for o in RANKED_OUTPUTS if o in run.result.output_names]
        if not wanted:
            continue
        try:
            q = run.result.final_quantiles(RANGE_95)
        except Exception:  # a result without samples or a surrogate to draw from: no range
            continue
        for output in wanted:
            da = q[output]
            if set(da.dims) - {"quantile"}:
                continue
            ranges.setdefault(name, {})[output] = [float(v) for v in da.values]
    return ranges


def summarize_routes(
    routes_run: RoutesRun, route_summaries: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """The top-level ``summary.json`` of a study with routes (schema in the module docstring)."""
    study = routes_run.study
    ranges = {name: output_ranges(run) for name, run in routes_run.routes.items()}
    scenarios: dict[str, Any] = {}
    warnings: list[str] = []
    for route in study.routes:
        if route.name not in route_summaries:
            continue
        entry = dict(route_summaries[route.name])
        warnings += [f"route {route.name}: {w}" for w in entry.get("warnings", [])]
        scenarios[route.name] = {
            "overrides": dict(route.overrides),
            "out_dir": f"{SCENARIOS_DIR}/{route.name}",
            **entry,
        }
    summary: dict[str, Any] = {
        "study": study.name,
        "backend": study.backend,
        "seed": study.seed,
        "study_sha256": study.sha256,
        "warnings": warnings,
        "scenarios": scenarios,
        "ranking": rank_routes({name: s for name, s in scenarios.items() if "methods" in s}, ranges=ranges),
    }
    if routes_run.errors:
        summary["errors"] = dict(routes_run.errors)
    return summary


def run_routes(
    study: Study,
    out_dir: str | Path | None,
    executor: Any | None = None,
    *,
    report: bool = True,
    **options: Any,
) -> RoutesRun:
    """Run every route of ``study`` with :func:`uqmob.runner.run_study` and rank them.

    ``options`` go to ``run_study`` (``batch_size``, ``progress``, ``fresh``). With ``out_dir``,
    each route is stored in ``out_dir/scenarios/NAME`` and ``out_dir/summary.json`` (and, with
    ``report``, ``out_dir/report.md``) are written. A route whose run fails does not stop the
    others; a :class:`~uqmob.errors.SimulationError` naming it is raised at the end.

    Examples
    --------
    >>> from uqmob.api import load_study
    >>> study = load_study({
    ...     "study": {"name": "doc", "backend": "ishigami", "seed": 1},
    ...     "scenario": {"a": 7.0},
    ...     "parameters": {"x1": {"distribution": "uniform", "lower": -3.14, "upper": 3.14}},
    ...     "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 20}],
    ...     "scenarios": [{"name": "a", "sweep": "a", "values": [1.0, 2.0]}],
    ... })
    >>> [route.name for route in study.routes]
    ['a-1', 'a-2']
    >>> sorted(run_routes(study, None).routes)
    ['a-1', 'a-2']
    """
    from uqmob.runner import run_study
    from uqmob.summary import summarize

    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        if out.exists() and not out.is_dir():
            raise UserInputError(f"--out {out}: exists and is not a folder; give a folder (it is created)")
        out.mkdir(parents=True, exist_ok=True)
        (out / SUMMARY).unlink(missing_ok=True)  # an old ranking never outlives the run replacing it
    routes_run = RoutesRun(study, out)
    summaries: dict[str, Mapping[str, Any]] = {}
    for route in study.routes:
        sub = route_dir(out, route.name) if out is not None else None
        try:
            routes_run.routes[route.name] = run_study(
                study.route_studies[route.name], sub, executor, report=report, **options
            )
            summaries[route.name] = summarize(routes_run.routes[route.name])
        except SimulationError as exc:  # one failing route must not take the others with it
            routes_run.errors[route.name] = str(exc)
            stored = sub / SUMMARY if sub is not None else None
            if stored is not None and stored.is_file():  # the methods that finished
                summaries[route.name] = json.loads(stored.read_text(encoding="utf-8"))
    routes_run.summary = summarize_routes(routes_run, summaries)
    if out is not None:
        text = json.dumps(routes_run.summary, indent=2, allow_nan=False) + "\n"
        atomic_write_text(out / SUMMARY, text)
        if report and routes_run.routes:
            from uqmob.report.hazards_section import write_routes_report

            write_routes_report(routes_run)
    if routes_run.errors:
        raise SimulationError(
            "; ".join(f"route {name}: {message}" for name, message in routes_run.errors.items())
        )
    return routes_run
