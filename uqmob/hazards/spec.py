"""The study file's ``[[hazards]]`` tables: parsed into hazards and checked, every problem at once.

Each entry has a ``name`` and a ``kind``; the other keys depend on the kind::

    [[hazards]]
    name = "rock"
    kind = "obstacle"            # circle: center + radius; polygon: vertices
    center = [6.0, -1.5]
    radius = 0.4
    footprint_radius = 0.35      # the rover's half-width counts (default 0)

    [[hazards]]
    name = "ridge"
    kind = "obstacle"
    vertices = [[8.0, 1.0], [10.0, 1.0], [10.0, 3.0]]

    [[hazards]]
    name = "reach_goal"
    kind = "goal"                # the hazard: not inside the region by the deadline
    center = [10.0, 0.0]
    radius = 1.0
    deadline_s = 60.0

    [[hazards]]
    name = "stay_on_route"
    kind = "corridor"            # the hazard: farther than max_distance from the polyline
    path = [[0.0, 0.0], [12.0, 0.0]]
    max_distance = 1.0

    [[hazards]]
    name = "tip_over"
    kind = "limit"               # above or below a threshold, optionally for sustained_s on end
    output = "roll"
    above = 30.0

    [[hazards]]
    name = "stuck"
    kind = "failed"              # runs the backend marked failed

Every kind also takes ``surrogate_check_runs`` (default 20: true-model reruns next to the
hazard's boundary for a PCE; 0 turns the check off) and ``rare_event`` (``"auto"``: subset
simulation when the surrogate's probability is below 1e-3; ``"subset-simulation"``, ``"form"``,
``"both"`` or ``"none"``). Planar kinds read the outputs ``x`` and ``y`` (keys ``x`` and ``y``
name others).

Problems are worded like the loader's (``study.toml: hazards[1] (name 'rock').radius = -1.0: must
be a positive number``): :func:`hazard_problems` returns them as strings for the loader to
collect with its own.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from uqmob.contract import is_real_number
from uqmob.errors import did_you_mean
from uqmob.hazards.geometry import Circle, Polygon, Polyline, polygon_problem
from uqmob.hazards.kinds import HAZARD_CLASSES, Corridor, Failed, Goal, Hazard, Limit, Obstacle

#: The name that stands for the union of all hazards in results.
ANY = "any"
RARE_EVENT_CHOICES = ("auto", "subset-simulation", "form", "both", "none")
DEFAULT_CHECK_RUNS = 20
#: At most this many reruns per hazard: the check is a correction near the boundary, not a Monte Carlo.
MAX_CHECK_RUNS = 10_000
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

_COMMON = ("name", "kind", "surrogate_check_runs", "rare_event")
_PLANAR = ("x", "y")
_REGION = ("center", "radius", "vertices")
KIND_KEYS: dict[str, tuple[str, ...]] = {
    "obstacle": (*_COMMON, *_REGION, "footprint_radius", *_PLANAR),
    "goal": (*_COMMON, *_REGION, "deadline_s", *_PLANAR),
    "corridor": (*_COMMON, "path", "max_distance", *_PLANAR),
    "limit": (*_COMMON, "output", "above", "below", "sustained_s"),
    "failed": _COMMON,
}


@dataclass(frozen=True)
class HazardSpec:
    """One ``[[hazards]]`` entry: the hazard and how its probability is estimated.

    Examples
    --------
    >>> specs, problems = parse_hazards([{"name": "stuck", "kind": "failed"}], "s.toml")
    >>> specs[0].hazard.kind, specs[0].check_runs, specs[0].rare_event, problems
    ('failed', 20, 'auto', [])
    """

    hazard: Hazard
    check_runs: int = DEFAULT_CHECK_RUNS
    rare_event: str = "auto"

    @property
    def name(self) -> str:
        return self.hazard.name


class _Entry:
    """One raw entry and the problems found in it, worded with its key path."""

    def __init__(self, raw: Mapping[str, Any], index: int, source: str) -> None:
        self.raw = raw
        name = raw.get("name")
        label = f" (name {name!r})" if isinstance(name, str) else ""
        self.where = f"{source}: hazards[{index}]{label}"
        self.problems: list[str] = []

    def problem(self, key: str | None, why: str) -> None:
        if key is None:
            self.problems.append(f"{self.where}: {why}")
        elif key in self.raw:
            self.problems.append(f"{self.where}.{key} = {_short(self.raw[key])}: {why}")
        else:
            self.problems.append(f"{self.where}.{key}: {why}")

    def number(
        self,
        key: str,
        *,
        required: bool = False,
        default: float | None = None,
        minimum: float | None = None,
        positive: bool = False,
    ) -> float | None:
        if key not in self.raw:
            if required:
                self.problem(key, "missing; required: a number")
            return default
        value = self.raw[key]
        if not is_real_number(value) or not math.isfinite(float(value)):
            self.problem(key, "must be a finite number")
            return default
        if positive and not float(value) > 0:
            self.problem(key, "must be a positive number")
            return default
        if minimum is not None and float(value) < minimum:
            self.problem(key, f"must be a number >= {minimum:g}")
            return default
        return float(value)

    def point(self, key: str, value: Any) -> tuple[float, float] | None:
        if (
            isinstance(value, list | tuple)
            and len(value) == 2
            and all(is_real_number(v) and math.isfinite(float(v)) for v in value)
        ):
            return (float(value[0]), float(value[1]))
        return None

    def points(self, key: str, least: int) -> tuple[tuple[float, float], ...] | None:
        value = self.raw.get(key)
        if not isinstance(value, list) or len(value) < least:
            self.problem(key, f"must be an array of at least {least} points [x, y] (metres)")
            return None
        points = [self.point(key, v) for v in value]
        bad = [i for i, p in enumerate(points) if p is None]
        if bad:
            self.problem(
                key, f"entry {bad[0]} = {_short(value[bad[0]])} is not a point [x, y] of two numbers"
            )
            return None
        return tuple(p for p in points if p is not None)

    def output_name(self, key: str, default: str, outputs: Sequence[str] | None) -> str:
        value = self.raw.get(key, default)
        if not isinstance(value, str):
            self.problem(key, "must be a string (an output name)")
            return default
        if outputs is not None and value not in outputs:
            self.problem(
                key,
                f"the backend has no such output{did_you_mean(value, outputs)}; outputs: "
                f"{', '.join(outputs)}",
            )
        return value


def _suggest(value: str, allowed: Sequence[str]) -> str:
    """A did-you-mean, also for the start of a longer name (``subset`` for ``subset-simulation``)."""
    prefixed = [a for a in allowed if value and a.startswith(value)]
    return f" (did you mean {prefixed[0]!r}?)" if len(prefixed) == 1 else did_you_mean(value, allowed)


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def parse_hazards(
    raw: Any,
    source: str = "<study>",
    *,
    outputs: Sequence[str] | None = None,
    extent: tuple[float, float, float, float] | None = None,
    analysis_outputs: Sequence[str] | None = None,
) -> tuple[tuple[HazardSpec, ...], list[str]]:
    """The hazards of a study file's ``hazards`` array, and one line per problem found.

    Parameters
    ----------
    raw
        The parsed TOML value of ``hazards`` (None when the file has none).
    source
        The file, for the messages.
    outputs
        The backend's output names when known: a hazard reading another output is a problem.
    extent
        ``(xmin, xmax, ymin, ymax)`` of the terrain when known: a goal outside it is a problem.
    analysis_outputs
        ``[analysis].outputs`` when given: the outputs the methods fit. A PCE estimates hazards
        on its surrogate, so a hazard reading an output left out of them is a problem.

    Examples
    --------
    >>> _, problems = parse_hazards([
    ...     {"name": "bowtie", "kind": "obstacle", "vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]},
    ...     {"name": "tip", "kind": "limit", "output": "rol", "above": 30.0},
    ... ], "s.toml", outputs=["x", "y", "roll"])
    >>> for line in problems:
    ...     print(line)
    s.toml: hazards[0] (name 'bowtie').vertices = [[0, 0], [1, 1], [1, 0], [0, 1]]: edges 1 ((0, 0)-(1, 1)) and 3 ((1, 0)-(0, 1)) cross: the polygon intersects itself
    s.toml: hazards[1] (name 'tip').output = 'rol': the backend has no such output (did you mean 'roll'?); outputs: x, y, roll
    """  # noqa: E501
    if raw is None:
        return (), []
    if not isinstance(raw, list) or not all(isinstance(e, Mapping) for e in raw):
        return (), [f"{source}: [hazards]: must be an array of tables ([[hazards]] entries)"]
    specs: list[HazardSpec] = []
    problems: list[str] = []
    seen: dict[str, int] = {}
    for index, entry_raw in enumerate(raw):
        entry = _Entry(entry_raw, index, source)
        spec = _parse_entry(entry, outputs, extent)
        name = entry_raw.get("name")
        if isinstance(name, str) and name in seen:
            entry.problem("name", f"duplicate; hazards[{seen[name]}] has the same name")
        if isinstance(name, str):
            seen.setdefault(name, index)
        if spec is not None and analysis_outputs is not None:
            for output in spec.hazard.outputs:
                if output not in analysis_outputs:
                    entry.problem(
                        None,
                        f"reads output {output!r}, which [analysis].outputs leaves out of the fitted "
                        f"outputs ({', '.join(analysis_outputs)}): add it there",
                    )
        problems.extend(entry.problems)
        if spec is not None and not entry.problems:
            specs.append(spec)
    return tuple(specs), problems


def _parse_entry(
    entry: _Entry, outputs: Sequence[str] | None, extent: tuple[float, float, float, float] | None
) -> HazardSpec | None:
    raw = entry.raw
    name = raw.get("name")
    if "name" not in raw:
        entry.problem("name", "missing; required: a string")
    elif not isinstance(name, str) or not _NAME.match(name):
        entry.problem(
            "name", "must start with a letter or digit and hold only letters, digits, '_', '.' and '-'"
        )
    elif name == ANY:
        entry.problem("name", f"{ANY!r} is reserved for the union of all hazards; choose another name")
    kind = raw.get("kind")
    if "kind" not in raw:
        entry.problem("kind", f"missing; allowed: {', '.join(HAZARD_CLASSES)}")
        return None
    if kind not in HAZARD_CLASSES:
        entry.problem(
            "kind",
            f"not allowed{did_you_mean(str(kind), HAZARD_CLASSES)}; allowed: {', '.join(HAZARD_CLASSES)}",
        )
        return None
    allowed = KIND_KEYS[kind]
    for key in raw:
        if key not in allowed:
            entry.problem(
                key,
                f"unknown key for {'an' if kind[:1] in 'aeiou' else 'a'} {kind} hazard"
                f"{did_you_mean(key, allowed)}; allowed: "
                f"{', '.join(sorted(allowed))}",
            )
    check_runs = raw.get("surrogate_check_runs", DEFAULT_CHECK_RUNS)
    if not (
        isinstance(check_runs, int) and not isinstance(check_runs, bool) and 0 <= check_runs <= MAX_CHECK_RUNS
    ):
        entry.problem("surrogate_check_runs", f"must be an integer in [0, {MAX_CHECK_RUNS}]")
        check_runs = DEFAULT_CHECK_RUNS
    rare_event = raw.get("rare_event", "auto")
    if rare_event not in RARE_EVENT_CHOICES:
        entry.problem(
            "rare_event",
            f"not allowed{_suggest(str(rare_event), RARE_EVENT_CHOICES)}; allowed: "
            f"{', '.join(RARE_EVENT_CHOICES)}",
        )
        rare_event = "auto"
    name = name if isinstance(name, str) else ""
    hazard = _hazard(entry, kind, name, outputs, extent)
    if hazard is None:
        return None
    return HazardSpec(hazard, int(check_runs), str(rare_event))


def _hazard(
    entry: _Entry,
    kind: str,
    name: str,
    outputs: Sequence[str] | None,
    extent: tuple[float, float, float, float] | None,
) -> Hazard | None:
    if kind == "failed":
        return Failed(name)
    if kind == "limit":
        output = entry.output_name("output", "", outputs) if "output" in entry.raw else None
        if output is None:
            entry.problem("output", "missing; required: the name of the output to limit")
        above = entry.number("above")
        below = entry.number("below")
        if ("above" in entry.raw) == ("below" in entry.raw):
            entry.problem(None, "give exactly one of 'above' and 'below' (the threshold)")
        sustained_s = entry.number("sustained_s", default=0.0, minimum=0.0)
        if output is None or entry.problems:
            return None
        return Limit(name, output=output, above=above, below=below, sustained_s=float(sustained_s or 0.0))
    x = entry.output_name("x", "x", outputs)
    y = entry.output_name("y", "y", outputs)
    if kind == "corridor":
        path = entry.points("path", 2)
        max_distance = entry.number("max_distance", required=True, positive=True)
        if path is not None and len(set(path)) < 2:
            entry.problem("path", "needs at least two distinct points")
            path = None
        if path is None or max_distance is None:
            return None
        return Corridor(name, x=x, y=y, path=Polyline(path), max_distance=max_distance)
    region = _region(entry)
    if kind == "obstacle":
        footprint = entry.number("footprint_radius", default=0.0, minimum=0.0)
        if region is None:
            return None
        return Obstacle(name, x=x, y=y, shape=region, footprint_radius=float(footprint or 0.0))
    deadline = entry.number("deadline_s", required=True, positive=True)
    if region is not None and extent is not None:
        xmin, xmax, ymin, ymax = region.bounds()
        exmin, exmax, eymin, eymax = extent
        if xmin < exmin or xmax > exmax or ymin < eymin or ymax > eymax:
            entry.problem(
                None,
                f"the goal region (x {xmin:g} to {xmax:g}, y {ymin:g} to {ymax:g} m) is not "
                f"inside the terrain (x {exmin:g} to {exmax:g}, y {eymin:g} to {eymax:g} m)",
            )
            return None
    if region is None or deadline is None:
        return None
    return Goal(name, x=x, y=y, region=region, deadline_s=deadline)


def _region(entry: _Entry) -> Circle | Polygon | None:
    """A circle (``center`` and ``radius``) or a polygon (``vertices``), never both."""
    raw = entry.raw
    circle = "center" in raw or "radius" in raw
    if circle and "vertices" in raw:
        entry.problem(None, "give either center and radius (a circle) or vertices (a polygon), not both")
        return None
    if not circle and "vertices" not in raw:
        entry.problem(None, "missing the shape: center and radius (a circle) or vertices (a polygon)")
        return None
    if circle:
        center = entry.point("center", raw.get("center"))
        if center is None:
            entry.problem("center", "must be a point [x, y] of two numbers (metres)")
        radius = entry.number("radius", required=True, positive=True)
        return Circle(center, radius) if center is not None and radius is not None else None
    vertices = entry.points("vertices", 3)
    if vertices is None:
        return None
    problem = polygon_problem(vertices)
    if problem:
        entry.problem("vertices", problem)
        return None
    return Polygon(vertices)


def study_hazard_problems(
    raw: Any,
    source: str,
    backend: str | None,
    options: Mapping[str, Any] | None,
    scenario: Mapping[str, Any] | None,
    analysis_outputs: Sequence[str] | None = None,
) -> tuple[tuple[HazardSpec, ...], list[str]]:
    """:func:`parse_hazards` with the outputs and terrain extent the backend declares, if any.

    The study loader's one call. The backend's ``output_template(scenario)`` names its outputs and
    an optional ``terrain_extent(scenario) -> (xmin, xmax, ymin, ymax)`` bounds the terrain; a
    backend that cannot be built (its problems are reported by the loader) checks neither.
    """
    outputs: list[str] | None = None
    extent: tuple[float, float, float, float] | None = None
    if raw is not None and backend is not None and options is not None:
        try:
            from uqmob.contract import STATUS
            from uqmob.registry import load_backend

            instance = load_backend(backend, dict(options))
            template = getattr(instance, "output_template", None)
            if callable(template):
                outputs = [str(v) for v in template(dict(scenario or {})).data_vars if v != STATUS]
            terrain_extent = getattr(instance, "terrain_extent", None)
            if callable(terrain_extent):
                found = terrain_extent(dict(scenario or {}))
                extent = None if found is None else tuple(float(v) for v in found)  # type: ignore[assignment]
        except Exception:
            outputs, extent = None, None
    return parse_hazards(raw, source, outputs=outputs, extent=extent, analysis_outputs=analysis_outputs)
