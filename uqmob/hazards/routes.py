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
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from uqmob.contract import is_real_number

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Route:
    """One route: its name and the ``[scenario]`` keys it sets."""

    name: str
    overrides: Mapping[str, Any]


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
                routes.append(Route(f"{name}-{_label(value)}", {**keys, key: value}))
        else:
            if not keys:
                problems.append(f"{where}: sets no [scenario] key; give the keys that differ, or a sweep")
                continue
            routes.append(Route(name, keys))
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


def _number(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and value is not None else math.inf


def rank_routes(
    summaries: Mapping[str, Mapping[str, Any]], method: str | None = None
) -> list[dict[str, Any]]:
    """The routes, safest first: by the probability of any hazard, then by its upper bound.

    ``summaries`` maps each route to its ``summary.json`` content; ``method`` picks the method
    whose estimates rank (default: the first method with hazards). Each row has the route, the
    method, ``probability`` and ``interval_95`` (or ``cov``) of "any", every hazard's probability and,
    where the route reports it, the final ``energy`` (mean and 5-95 % range).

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
        energy = entry.get("final", {}).get("energy")
        if isinstance(energy, Mapping):
            quantiles = energy.get("quantiles", {})
            row["energy"] = {
                "units": energy.get("units"),
                "mean": energy.get("mean"),
                "range_90": [quantiles.get("0.05"), quantiles.get("0.95")],
            }
        rows.append(row)

    def order(row: dict[str, Any]) -> tuple[float, float]:
        upper = row.get("interval_95", [None, None])[1] if "interval_95" in row else row.get("probability")
        return (_number(row["probability"]), _number(upper))

    rows.sort(key=order)
    for rank, row in enumerate(rows, start=1):
        row["rank"] = rank
    return rows
