"""Report: hazard probabilities of a study, and the ranking and map of a study's routes.

- :func:`section_lines`: for ``report.md`` of a study with ``[[hazards]]``, one table per method
  (hazard, probability, 95 % interval or coefficient of variation, estimator, model runs,
  surrogate evaluations, and the ellipse estimate next to it), read from each method's hazard
  summary (:func:`uqmob.hazards.report.method_hazards_summary`). Nothing without hazards.
- :func:`write_routes_report`: ``OUT/report.md`` of a study with ``[[scenarios]]``: the routes
  ranked (:func:`uqmob.hazards.routes.rank_routes`) and a map with every route's mean path, its
  95 % ellipses, the obstacles, corridors and goals (``OUT/figures/routes_map.png``).

The report reads results; it never runs anything (no runner import).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from uqmob.hazards.report import method_hazards_summary
from uqmob.store import atomic_write, atomic_write_text

#: The ellipses drawn along each route's mean path (at this many times, the last included).
MAP_ELLIPSES = 6
MAP_PROBABILITY = 0.95


def _probability(value: Any) -> str:
    if not isinstance(value, int | float) or value is None or not math.isfinite(float(value)):
        return "-"
    return f"{float(value):.4g}"


def _spread(entry: Mapping[str, Any]) -> str:
    """``[low, high]`` of a 95 % interval, or ``cov X`` (subset simulation), or ``-``."""
    interval = entry.get("interval_95")
    if isinstance(interval, Sequence) and len(interval) == 2:
        return f"[{_probability(interval[0])}, {_probability(interval[1])}]"
    if entry.get("cov") is not None:
        return f"cov {_probability(entry['cov'])}"
    return "-"


def hazard_table(hazards: Mapping[str, Mapping[str, Any]]) -> pd.DataFrame:
    """One row per hazard (``any`` last) of a method's ``hazards`` summary entry.

    Examples
    --------
    >>> entry = {"any": {"probability": 0.2, "interval_95": [0.15, 0.26], "estimator": "fraction of runs",
    ...                  "model_runs": 100, "surrogate_evaluations": 0},
    ...          "rock": {"probability": 0.2, "interval_95": [0.15, 0.26], "estimator": "fraction of runs",
    ...                   "model_runs": 100, "surrogate_evaluations": 0,
    ...                   "estimates": {"ellipse": {"probability": 0.19}}}}
    >>> columns = ["hazard", "probability", "95 % interval or cov", "ellipse estimate"]
    >>> hazard_table(entry)[columns].values.tolist()
    [['rock', '0.2', '[0.15, 0.26]', '0.19'], ['any', '0.2', '[0.15, 0.26]', '-']]
    """
    names = [n for n in hazards if n != "any"] + (["any"] if "any" in hazards else [])
    rows = []
    for name in names:
        entry = hazards[name]
        ellipse = entry.get("estimates", {}).get("ellipse", {})
        rows.append(
            {
                "hazard": name,
                "probability": _probability(entry.get("probability")),
                "95 % interval or cov": _spread(entry),
                "estimator": str(entry.get("estimator", "-")),
                "model runs": int(entry.get("model_runs", 0)),
                "surrogate evaluations": int(entry.get("surrogate_evaluations", 0)),
                "ellipse estimate": _probability(ellipse.get("probability")),
            }
        )
    return pd.DataFrame(rows)


def _csv_writer(table: pd.DataFrame) -> Any:
    def write(tmp: Path) -> None:
        table.to_csv(tmp, index=False)

    return write


def section_lines(
    study_run: Any, out: Path, figures_dir: str = "figures", tables_dir: str = "tables"
) -> list[str]:
    """The hazards section of a study's ``report.md`` (empty without hazards); CSVs into ``out``."""
    from uqmob.report.markdown import markdown_table

    lines: list[str] = []
    for name, run in study_run.methods.items():
        hazards = method_hazards_summary(run)
        if not hazards:
            continue
        table = hazard_table(hazards)
        csv = out / tables_dir / f"hazards_{name}.csv"
        atomic_write(csv, _csv_writer(table))
        lines += [f"### {name}", "", markdown_table(table), "", f"(CSV: `{tables_dir}/{csv.name}`)", ""]
    if not lines:
        return []
    return [
        "## Hazard probabilities",
        "",
        "By the end of the drive (first passage), per `[[hazards]]` entry and for any of them. "
        "The estimator and its assumptions are in docs/hazards.md; the ellipse estimate takes the "
        "position as Gaussian at each time (the paper's ellipses), for comparison.",
        "",
        *lines,
    ]


# -- routes -----------------------------------------------------------------------------------------


def _range(entry: Mapping[str, Any] | None) -> str:
    if not entry:
        return "-"
    low, high = entry.get("range_95") or entry.get("range_90") or (None, None)
    label = "95 %" if entry.get("range_95") else "90 %"
    return f"{_probability(entry.get('mean'))} ({label}: {_probability(low)} to {_probability(high)})"


def ranking_table(ranking: Sequence[Mapping[str, Any]], overrides: Mapping[str, Any]) -> pd.DataFrame:
    """The routes, safest first: P(any) with its interval, each hazard, time to goal and energy.

    Examples
    --------
    >>> rows = [{"rank": 1, "scenario": "b", "method": "mc", "probability": 0.05,
    ...          "interval_95": [0.01, 0.1], "hazards": {"rock": 0.05}}]
    >>> ranking_table(rows, {"b": {"heading_deg": 15}}).values.tolist()
    [[1, 'b', 'heading_deg = 15', 'mc', '0.05', '[0.01, 0.1]', '0.05']]
    """
    hazard_names: list[str] = []
    for row in ranking:
        hazard_names += [h for h in row.get("hazards", {}) if h not in hazard_names]
    rows = []
    for row in ranking:
        keys = overrides.get(str(row["scenario"]), {})
        record: dict[str, Any] = {
            "rank": int(row["rank"]),
            "route": str(row["scenario"]),
            "keys": ", ".join(f"{k} = {v}" for k, v in keys.items()) or "-",
            "method": str(row.get("method") or "-"),
            "P(any hazard)": _probability(row.get("probability")),
            "95 % interval or cov": _spread(row),
        }
        for hazard in hazard_names:
            record[f"P({hazard})"] = _probability(row.get("hazards", {}).get(hazard))
        for output, label in (("time_to_goal", "time to goal"), ("energy", "energy")):
            if any(output in r for r in ranking):
                units = next((r[output].get("units") for r in ranking if output in r), "")
                record[f"{label} [{units}]"] = _range(row.get(output))
        rows.append(record)
    return pd.DataFrame(rows)


def _draw_hazards(ax: Any, hazards: Sequence[Any]) -> None:
    """Obstacles (grey, footprint dashed), corridors (blue band) and goals (green) on ``ax``."""
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Polygon as PolygonPatch

    from uqmob.hazards.geometry import Circle

    def shape_patch(shape: Any, **style: Any) -> Any:
        if isinstance(shape, Circle):
            return CirclePatch(shape.center, shape.radius, **style)
        return PolygonPatch(np.asarray(shape.vertices, dtype=float), closed=True, **style)

    for spec in hazards:
        hazard = getattr(spec, "hazard", spec)
        kind = getattr(hazard, "kind", "")
        if kind == "obstacle":
            ax.add_patch(shape_patch(hazard.shape, facecolor="0.55", edgecolor="0.25", alpha=0.8, zorder=1))
            if hazard.footprint_radius > 0 and isinstance(hazard.shape, Circle):
                grown = Circle(hazard.shape.center, hazard.shape.radius + hazard.footprint_radius)
                ax.add_patch(shape_patch(grown, fill=False, edgecolor="0.25", linestyle=":", zorder=1))
            ax.plot([], [], color="0.55", linewidth=6, label=f"{hazard.name} (obstacle)")
        elif kind == "goal":
            ax.add_patch(shape_patch(hazard.region, facecolor="#009E73", alpha=0.25, edgecolor="#009E73"))
            ax.plot(
                [],
                [],
                color="#009E73",
                linewidth=6,
                alpha=0.4,
                label=f"{hazard.name} (goal by {hazard.deadline_s:g} s)",
            )
        elif kind == "corridor":
            v = np.asarray(hazard.path.vertices, dtype=float)
            d = float(hazard.max_distance)
            for a, b in itertools.pairwise(v):  # the band: one rectangle per segment ...
                n = np.array([a[1] - b[1], b[0] - a[0]]) / max(float(np.hypot(*(b - a))), 1e-300) * d
                band = np.array([a + n, b + n, b - n, a - n])
                ax.add_patch(PolygonPatch(band, facecolor="#56B4E9", alpha=0.12, edgecolor="none", zorder=0))
            for p in v:  # ... and a disc at each vertex
                ax.add_patch(
                    CirclePatch(tuple(p), d, facecolor="#56B4E9", alpha=0.12, edgecolor="none", zorder=0)
                )
            ax.plot(
                v[:, 0],
                v[:, 1],
                color="#56B4E9",
                linestyle="--",
                linewidth=0.8,
                label=f"{hazard.name} (corridor)",
            )


def _zoom(ax: Any, boxes: Sequence[tuple[float, float, float, float]], hazards: Sequence[Any]) -> None:
    """Limits around the routes (paths and ellipses), widened to take in every hazard region that
    is small next to them (a rock, a goal); large ones (a ditch, a half-plane) are cut at the edge."""
    b = np.asarray(boxes, dtype=float)
    xmin, xmax, ymin, ymax = b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max()
    span = max(xmax - xmin, ymax - ymin, 1e-9)
    for spec in hazards:
        hazard = getattr(spec, "hazard", spec)
        shape = (
            getattr(hazard, "shape", None) or getattr(hazard, "region", None) or getattr(hazard, "path", None)
        )
        if shape is None or not hasattr(shape, "bounds") or getattr(hazard, "kind", "") == "corridor":
            continue
        hx0, hx1, hy0, hy1 = shape.bounds()
        if max(hx1 - hx0, hy1 - hy0) <= 2 * span:
            xmin, xmax, ymin, ymax = min(xmin, hx0), max(xmax, hx1), min(ymin, hy0), max(ymax, hy1)
    pad = 0.15 * max(xmax - xmin, ymax - ymin, 1e-9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)


def routes_map(routes_run: Any, ranking: Sequence[Mapping[str, Any]], png: Path) -> Path | None:
    """Every route's mean path with 95 % ellipses along it, and the hazards; None without x, y."""
    from uqmob.ellipses import ellipse_patches
    from uqmob.report import style

    methods = {str(r["scenario"]): r.get("method") for r in ranking}
    with style.context():
        fig = style.new_figure(6.5, 4.2)
        ax = fig.add_subplot()
        _draw_hazards(ax, routes_run.study.hazards)
        drawn = 0
        box: list[tuple[float, float, float, float]] = []
        for i, (name, study_run) in enumerate(routes_run.routes.items()):
            method = methods.get(name) or next(iter(study_run.methods), None)
            run = study_run.methods.get(method)
            if run is None or not {"x", "y"} <= set(run.result.output_names):
                continue
            mean = run.result.mean()
            colour = style.colour(i)
            rank = next((r["rank"] for r in ranking if r["scenario"] == name), None)
            label = f"{rank}. {name}" if rank is not None else name
            ax.plot(
                mean["x"].values, mean["y"].values, color=colour, linestyle=style.linestyle(i), label=label
            )
            ellipses = run.result.ellipses("x", "y", [MAP_PROBABILITY]).sel(probability=MAP_PROBABILITY)
            if "time" in ellipses.dims:
                n = ellipses.sizes["time"]
                ellipses = ellipses.isel(
                    time=np.unique(np.linspace(0, n - 1, MAP_ELLIPSES + 1).astype(int)[1:])
                )
            for patch in ellipse_patches(ellipses, fill=False, edgecolor=colour, linewidth=0.7):
                ax.add_patch(patch)
            reach = float(np.nanmax(ellipses["semi_major"].values, initial=0.0))
            box.append(
                (
                    float(np.nanmin(mean["x"].values)) - reach,
                    float(np.nanmax(mean["x"].values)) + reach,
                    float(np.nanmin(mean["y"].values)) - reach,
                    float(np.nanmax(mean["y"].values)) + reach,
                )
            )
            drawn += 1
        if not drawn:
            return None
        _zoom(ax, box, routes_run.study.hazards)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"Routes of {routes_run.study.name}: mean paths, {MAP_PROBABILITY:.0%} ellipses")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=min(4, drawn + 1), frameon=False)
        return style.save(fig, png)


def write_routes_report(routes_run: Any) -> Path:
    """Write ``OUT/report.md`` of a study with routes (a :class:`uqmob.routes_run.RoutesRun`)."""
    from uqmob.report.markdown import markdown_table

    out = Path(routes_run.out_dir)
    ranking = routes_run.ranking
    overrides = {route.name: dict(route.overrides) for route in routes_run.study.routes}
    table = ranking_table(ranking, overrides)
    atomic_write(out / "tables" / "ranking.csv", lambda tmp: table.to_csv(tmp, index=False))
    parts = [
        f"# Routes of {routes_run.study.name}",
        "",
        f"{len(routes_run.study.routes)} routes (`[[scenarios]]`), each run as a study of its own in "
        "`scenarios/NAME/` (its own report there). Ranked by the probability of any hazard, then by the "
        "upper end of its interval; the method is the first with hazards.",
        "",
        "## Ranking",
        "",
        markdown_table(table) if not table.empty else "No route finished.",
        "",
        "(CSV: `tables/ranking.csv`)",
        "",
    ]
    if routes_run.errors:
        parts += ["## Failed routes", "", *(f"- {n}: {m}" for n, m in routes_run.errors.items()), ""]
    png = routes_map(routes_run, ranking, out / "figures" / "routes_map.png")
    if png is not None:
        parts += [
            "## Map",
            "",
            f"![Routes]({png.relative_to(out).as_posix()})",
            "",
            "Mean paths with the 95 % confidence ellipses at a few times; obstacles grey (dotted: grown by "
            "the footprint radius), goals green, corridors blue.",
            "",
        ]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(parts).rstrip() + "\n")
    return path
