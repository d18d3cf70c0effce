"""Route comparison: several scenarios of one study, ranked by their hazard probabilities.

A study's ``[[scenarios]]`` entries each name a route and the ``[scenario]`` keys that differ, or a
sweep over one key::

    [[scenarios]]
    name = "direct"
    heading_deg = 0.0

    [[scenarios]]
    name = "heading"            # routes heading-0, heading-15, heading-30
    sweep = "heading_deg"
    values = [0.0, 15.0, 30.0]

:func:`route_study_texts` writes each route as a study of its own (the ``[scenario]`` table with
the route's keys merged in), so the loader checks every route against the backend exactly as a
study file; :func:`rank_routes` orders the routes' ``summary.json`` entries by the probability of
any hazard. Running the routes is the runner's part (this package never imports it).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from uqmob.contract import is_real_number

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Route:
    """One route: its name and the ``[scenario]`` keys it sets."""

    name: str
    overrides: Mapping[str, Any]
    #: The index of the ``[[scenarios]]`` entry it comes from (a sweep gives several routes).
    entry: int = 0


def _label(value: Any) -> str:
    if is_real_number(value):
        return f"{float(value):g}"
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(value)).strip("_") or "value"


def parse_routes(raw: Any, source: str = "<study>") -> tuple[tuple[Route, ...], list[str]]:
    """The routes of a study's ``scenarios`` array and one line per problem.

    Examples
    --------
    >>> sweep = {"name": "h", "sweep": "heading_deg", "values": [15, 30]}
    >>> routes, problems = parse_routes([{"name": "direct", "heading_deg": 0.0}, sweep])
    >>> [(r.name, dict(r.overrides)) for r in routes], problems
    ([('direct', {'heading_deg': 0.0}), ('h-15', {'heading_deg': 15}), ('h-30', {'heading_deg': 30})], [])
    >>> for line in parse_routes([{"name": "a", "sweep": "x"}, {"heading_deg": 1.0}], "s.toml")[1]:
    ...     print(line)
    s.toml: scenarios[0] (name 'a').values: missing; a sweep needs values = [...] (at least one)
    s.toml: scenarios[1].name: missing; required: a string
    """
    if raw is None:
        return (), []
    if not isinstance(raw, list) or not all(isinstance(e, Mapping) for e in raw):
        return (), [f"{source}: [scenarios]: must be an array of tables ([[scenarios]] entries)"]
    routes: list[Route] = []
    problems: list[str] = []
    for i, entry in enumerate(raw):
        name = entry.get("name")
        where = f"{source}: scenarios[{i}]" + (f" (name {name!r})" if isinstance(name, str) else "")
        if "name" not in entry:
            problems.append(f"{where}.name: missing; required: a string")
            continue
        if not isinstance(name, str) or not _NAME.match(name):
            problems.append(
                f"{where}.name = {name!r}: must start with a letter or digit and hold only letters, "
                "digits, '_', '.' and '-'"
            )
            continue
        keys = {k: v for k, v in entry.items() if k != "name"}
        if "sweep" in keys or "values" in keys:
            key, values = keys.pop("sweep", None), keys.pop("values", None)
            if not isinstance(key, str):
                problems.append(f"{where}.sweep: missing or not a string; a sweep names one [scenario] key")
                continue
            if not isinstance(values, list) or not values:
                problems.append(f"{where}.values: missing; a sweep needs values = [...] (at least one)")
                continue
            for value in values:
                routes.append(Route(f"{name}-{_label(value)}", {**keys, key: value}, i))
        else:
            if not keys:
                problems.append(f"{where}: sets no [scenario] key; give the keys that differ, or a sweep")
                continue
            routes.append(Route(name, keys, i))
    seen: dict[str, int] = {}
    for route in routes:
        seen[route.name] = seen.get(route.name, 0) + 1
    for name, count in seen.items():
        if count > 1:
            problems.append(f"{source}: [[scenarios]]: the route name {name!r} is used {count} times")
    return tuple(routes), problems


def route_study_texts(text: str, routes: tuple[Route, ...]) -> dict[str, str]:
    """Each route as the TOML text of a study of its own: ``[scenario]`` with the route's keys, no
    ``[[scenarios]]``, the study's name suffixed with the route's (so stores never mix).

    Examples
    --------
    >>> texts = route_study_texts('[study]\\nname = "s"\\n[scenario]\\nslope_deg = 10.0\\n',
    ...                           (Route("flat", {"slope_deg": 0.0}),))
    >>> print(texts["flat"])
    [study]
    name = "s.flat"
    <BLANKLINE>
    [scenario]
    slope_deg = 0.0
    <BLANKLINE>
    """
    from uqmob.api import study_toml

    raw = tomllib.loads(text)
    raw.pop("scenarios", None)
    out = {}
    for route in routes:
        data = dict(raw)
        data["study"] = {
            **dict(raw.get("study", {})),
            "name": f"{raw.get('study', {}).get('name', 'study')}.{route.name}",
        }
        data["scenario"] = {**dict(raw.get("scenario", {})), **dict(route.overrides)}
        out[route.name] = study_toml(data)
    return out


def route_source(source: str, route: Route) -> str:
    """What a route's messages start with: the file, the ``[[scenarios]]`` entry and the route.

    Examples
    --------
    >>> route_source("s.toml", Route("h-15", {"heading_deg": 15}, 1))
    "s.toml: scenarios[1] (route 'h-15')"
    """
    return f"{source}: scenarios[{route.entry}] (route {route.name!r})"


def route_problems(
    text: str,
    raw: Any,
    source: str,
    problems: list[str],
    parse: Callable[[str, str], Any],
) -> tuple[tuple[Route, ...], dict[str, Any]]:
    """The routes of ``raw`` (a study's ``scenarios`` array) and each route's study, checked.

    ``parse(route_text, route_source)`` validates one route's study (the loader's ``parse_study``)
    and raises :class:`~uqmob.errors.StudyError`. Every problem is appended to ``problems``, once:
    a route's line that the study itself already has (a bad method is every route's) is left
    out, and within a sweep an unknown key is named by its first route only.
    """
    from uqmob.errors import StudyError

    routes, found = parse_routes(raw, source)
    problems.extend(found)
    studies: dict[str, Any] = {}
    if not routes:
        return routes, studies
    try:
        texts = route_study_texts(text, routes)
    except (ValueError, TypeError) as exc:  # a value study_toml cannot write (it came from TOML: rare)
        problems.append(f"{source}: [[scenarios]]: cannot write the routes as studies: {exc}")
        return routes, studies
    seen: set[tuple[int, str]] = set()
    for route in routes:
        where = route_source(source, route)
        try:
            studies[route.name] = parse(texts[route.name], where)
        except StudyError as exc:
            for line in exc.problems:
                rest = line.removeprefix(f"{where}: ")
                if f"{source}: {rest}" in problems:
                    continue  # the study's own problem, reported once already
                signature = re.sub(r"^(\[scenario\]\.\w+) = [^:]*: unknown", r"\1: unknown", rest)
                if (route.entry, signature) in seen:
                    continue
                seen.add((route.entry, signature))
                problems.append(line)
    return routes, studies


def _number(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and value is not None else math.inf


#: Outputs a route's ranking row reports (mean, 90 % and, when given, 95 % range) where they exist.
RANKED_OUTPUTS = ("time_to_goal", "energy")


def rank_routes(
    summaries: Mapping[str, Mapping[str, Any]],
    method: str | None = None,
    ranges: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
) -> list[dict[str, Any]]:
    """The routes, safest first: by the probability of any hazard, then by its upper bound.

    ``summaries`` maps each route to its ``summary.json`` content; ``method`` picks the method
    whose estimates rank (default: the first method with hazards). Each row has the route, the
    method, ``probability`` and ``interval_95`` (or ``cov``) of "any", every hazard's probability and,
    for each of :data:`RANKED_OUTPUTS` the route reports (``energy``, ``time_to_goal``), its final
    mean and 5-95 % range (``range_90``) and, from ``ranges[route][method][output]`` (the 2.5 and
    97.5 % quantiles, which ``summary.json`` does not store), ``range_95``.

    Examples
    --------
    >>> one = {"methods": {"mc": {"hazards": {"any": {"probability": 0.2, "interval_95": [0.1, 0.3]},
    ...                                      "rock": {"probability": 0.2}}}}}
    >>> two = {"methods": {"mc": {"hazards": {"any": {"probability": 0.05, "interval_95": [0.01, 0.1]},
    ...                                      "rock": {"probability": 0.05}}}}}
    >>> [(r["rank"], r["scenario"], r["probability"]) for r in rank_routes({"a": one, "b": two})]
    [(1, 'b', 0.05), (2, 'a', 0.2)]
    """
    rows = []
    for route, summary in summaries.items():
        methods = summary.get("methods", {})
        chosen = (
            method if method is not None else next((m for m, e in methods.items() if "hazards" in e), None)
        )
        entry = methods.get(chosen, {}) if chosen is not None else {}
        hazards = entry.get("hazards", {})
        union = hazards.get("any", {})
        row: dict[str, Any] = {
            "scenario": route,
            "method": chosen,
            "probability": union.get("probability"),
            "hazards": {name: h.get("probability") for name, h in hazards.items() if name != "any"},
        }
        for key in ("interval_95", "cov", "estimator"):
            if key in union:
                row[key] = union[key]
        for output in RANKED_OUTPUTS:
            final = entry.get("final", {}).get(output)
            if not isinstance(final, Mapping):
                continue
            quantiles = final.get("quantiles", {})
            row[output] = {
                "units": final.get("units"),
                "mean": final.get("mean"),
                "range_90": [quantiles.get("0.05"), quantiles.get("0.95")],
            }
            given = ((ranges or {}).get(route, {}).get(chosen or "", {})).get(output)
            if given is not None:
                row[output]["range_95"] = [float(v) for v in given]
        rows.append(row)

    def order(row: dict[str, Any]) -> tuple[float, float]:
        upper = row.get("interval_95", [None, None])[1] if "interval_95" in row else row.get("probability")
        return (_number(row["probability"]), _number(upper))

    rows.sort(key=order)
    for rank, row in enumerate(rows, start=1):
        row["rank"] = rank
    return rows
