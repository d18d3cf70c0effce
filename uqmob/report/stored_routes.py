"""``uqmob report DIR`` for the folder of a study with ``[[scenarios]]`` (routes).

Such a folder (:mod:`uqmob.routes_run`) holds no method files of its own: each route is a study in
``DIR/scenarios/NAME/``, and ``DIR/summary.json`` ranks them. :func:`rewrite_routes_report`
rewrites, from the stored runs only (no backend, nothing run), every route's ``summary.json`` and
``report.md``, then the top-level ``summary.json`` (the ranking recomputed from the routes'
summaries) and ``report.md`` with its map, as ``uqmob run`` wrote them.

The top-level study is rebuilt from what the folder keeps: each route's stored study (its own
text, with the study's hazards, methods and analysis) and, from ``DIR/summary.json``, the study's
name, hash and each route's ``[scenario]`` overrides, in their order. A route whose run failed
(no method files) keeps its stored error.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from uqmob.errors import UserInputError
from uqmob.store import atomic_write_text

SUMMARY = "summary.json"


def stored_routes(out: Path) -> dict[str, Any] | None:
    """``DIR/summary.json`` when ``out`` is the folder of a study with routes (it has no method
    files of its own and its summary has ``scenarios``), else None."""
    path = out / SUMMARY
    if not path.is_file() or any(p for p in out.glob("*.nc") if not p.name.startswith(".tmp-")):
        return None
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or not isinstance(summary.get("scenarios"), dict):
        return None
    return summary


def rewrite_routes_report(out: str | Path) -> Path:
    """Rewrite the summaries and reports of a routes folder ``out`` (see the module docs); the
    top-level ``report.md``'s path.

    Raises
    ------
    UserInputError
        When ``out`` is not such a folder, or none of its routes has stored results.
    """
    from uqmob.hazards.routes import Route
    from uqmob.report.hazards_section import write_routes_report
    from uqmob.routes_run import SCENARIOS_DIR, RoutesRun, summarize_routes
    from uqmob.runner import finish, load_study_run
    from uqmob.summary import summarize

    out = Path(out)
    stored = stored_routes(out)
    if stored is None:
        raise UserInputError(
            f"{out}: not the folder of a study with [[scenarios]] (expected {SUMMARY} with 'scenarios')"
        )
    entries: dict[str, Any] = stored["scenarios"]
    errors = {str(k): str(v) for k, v in (stored.get("errors") or {}).items()}
    runs: dict[str, Any] = {}
    summaries: dict[str, Any] = {}
    for name in [*entries, *(n for n in errors if n not in entries)]:
        sub = out / SCENARIOS_DIR / name
        if not any(sub.glob("*.nc")):
            errors.setdefault(name, f"no stored results in {SCENARIOS_DIR}/{name}")
            continue
        study_run = load_study_run(sub)
        finish(study_run, report=True)  # the route's own summary.json and report.md
        runs[name] = study_run
        summaries[name] = summarize(study_run)
    if not runs:
        raise UserInputError(f"{out}: no route has stored results under {SCENARIOS_DIR}/ (nothing to report)")
    first = next(iter(runs.values())).study
    routes = tuple(
        Route(name, dict(entries.get(name, {}).get("overrides", {})))
        for name in [*entries, *(n for n in runs if n not in entries)]
    )
    study = dataclasses.replace(
        first,
        name=str(stored.get("study", first.name)),
        routes=routes,
        route_studies={name: run.study for name, run in runs.items()},
    )
    routes_run = RoutesRun(study, out, routes=runs, errors={n: e for n, e in errors.items() if n not in runs})
    summary = summarize_routes(routes_run, summaries)
    # the study's own text is not kept in the folder: its hash is the one the run recorded
    summary["study_sha256"] = stored.get("study_sha256", summary["study_sha256"])
    routes_run.summary = summary
    atomic_write_text(out / SUMMARY, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return write_routes_report(routes_run)
