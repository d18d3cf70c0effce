"""Assemble ``report.md`` from the tables and figures."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from uqmob.report import adaptive, figures, interactions, study_record, style, tables
from uqmob.store import atomic_write, atomic_write_text

REPORT = "report.md"
FIGURES_DIR = "figures"
TABLES_DIR = "tables"


def markdown_table(df: pd.DataFrame, resolution: Sequence[float] | None = None) -> str:
    """A GitHub-flavoured Markdown table; floats with 4 significant digits, or, where a row has a
    ``resolution`` (the spread of its numbers, say), as many more as tell numbers that differ by
    it apart (at most 8): a roll of 10.0165 deg with a std of 0.00025 deg reads 10.01652, not 10.02.

    Examples
    --------
    >>> print(markdown_table(pd.DataFrame({"a": [1.23456], "b": ["x"]})))
    | a | b |
    |---|---|
    | 1.235 | x |
    >>> print(markdown_table(pd.DataFrame({"mean": [10.016523], "std": [0.00025]}), [0.00025]))
    | mean | std |
    |---|---|
    | 10.01652 | 0.00025 |
    """
    header = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    lines = [header, rule]
    steps = [math.nan] * len(df) if resolution is None else list(resolution)
    for row, step in zip(df.itertuples(index=False), steps, strict=True):
        lines.append("| " + " | ".join(_cell(v, step) for v in row) + " |")
    return "\n".join(lines)


def _cell(value: Any, step: float = math.nan) -> str:
    if isinstance(value, float):
        return "NaN" if math.isnan(value) else f"{value:.{digits_to_resolve(value, step)}g}"
    return str(value)


def digits_to_resolve(value: float, step: float, least: int = 4, most: int = 8) -> int:
    """Significant digits that show ``value`` to a resolution of about ``step / 10``.

    Examples
    --------
    >>> digits_to_resolve(10.0165, 0.00025), digits_to_resolve(0.23, 0.05), digits_to_resolve(3e-5, 2e-4)
    (7, 4, 4)
    """
    if not (math.isfinite(step) and step > 0 and math.isfinite(value) and value != 0):
        return least
    return int(min(max(least, 2 + math.ceil(math.log10(abs(value) / step))), most))


def row_resolution(df: pd.DataFrame, spread_suffix: str) -> list[float]:
    """Per row, the smallest value of the columns ending in ``spread_suffix`` (`` std``, `` 2 sigma``).

    Examples
    --------
    >>> df = pd.DataFrame({"a mean": [10.0165, 0.28], "a std": [0.00025, 0.036], "b std": [0.0003, 0.03]})
    >>> row_resolution(df, " std")
    [0.00025, 0.03]
    """
    columns = [c for c in df.columns if str(c).endswith(spread_suffix)]
    spreads = df[columns].abs().where(df[columns].abs() > 0)
    return [float(v) for v in spreads.min(axis=1, skipna=True).fillna(math.nan)]


#: The paper whose table and figure numbers the report's sections carry.
PAPER = (
    'Ishigami, Kewlani & Iagnemma, "Statistical Mobility Prediction for Planetary Surface '
    'Exploration Rovers in Uncertain Terrain"'
)


def rover_like(study_run: Any) -> bool:
    """Whether the study reports what the paper's tables and figures need (a position ``x``, ``y``
    or Table IV's orientation and slip): then the report carries the paper's numbering."""
    first = next(iter(study_run.methods.values()), None)
    if first is None:
        return False
    names = set(map(str, first.result.output_names))
    return tables.has_position(study_run) or all(key in names for key, _ in tables.TABLE_IV)


def run_warnings(study_run: Any) -> list[str]:
    """The study's own warnings (failed or dropped runs, ...; ``StudyRun.warnings``) as report lines."""
    lines = []
    for warning in getattr(study_run, "warnings", None) or []:
        text = str(warning).strip()
        lines.append(text if text.startswith("**Warning") else f"**Warning:** {text}")
    return lines


def write_report(study_run: Any) -> Path:
    """Write ``report.md``, ``figures/*.png`` and ``*.pdf``, and ``tables/*.csv`` into the study's folder.

    A section whose outputs the study does not have (a path, a wheel, a surrogate) is left out, so
    the report of any backend holds only what applies to it; ``figures/`` is made only when
    there is a figure to put in it. The figures are drawn at the end, two at a time where there are
    two CPUs (:func:`uqmob.report.style.deferred_saves`).
    """
    with style.deferred_saves():
        return _write_report(study_run)


def _write_report(study_run: Any) -> Path:
    out: Path = study_run.out_dir
    (out / TABLES_DIR).mkdir(exist_ok=True)
    figures_dir = out / FIGURES_DIR
    study = study_run.study
    rover = rover_like(study_run)
    numbered = (lambda title, number: f"{title} ({number})") if rover else (lambda title, number: title)
    parts = [f"# Study report: {study.name}", ""]
    # warnings first, so nobody misses them: the study's own (failed or dropped runs), then poor fits
    warnings = run_warnings(study_run) + tables.surrogate_warnings(study_run)
    parts += [line for warning in warnings for line in (f"> {warning}", "")]
    if study.description:
        parts += [study.description, ""]
    if rover:
        parts += [f"Table and figure numbers refer to {PAPER}.", ""]

    def section(
        title: str,
        stem: str,
        table: tables.Table,
        level: str = "##",
        resolution: Sequence[float] | None = None,
    ) -> None:
        df, note = table
        parts.extend([f"{level} {title}", ""])
        if df is not None:
            csv = out / TABLES_DIR / f"{stem}.csv"
            atomic_write(csv, lambda tmp: df.to_csv(tmp, index=False))
            parts.extend([markdown_table(df, resolution), "", f"{note} (CSV: `{TABLES_DIR}/{csv.name}`)", ""])
        else:
            parts.extend([f"_{note}_", ""])

    def optional(title: str, stem: str, table: tables.Table, spread_suffix: str | None = None) -> None:
        """A section only when its table applies."""
        if table[0] is not None:
            resolution = row_resolution(table[0], spread_suffix) if spread_suffix else None
            section(title, stem, table, resolution=resolution)
        else:
            (out / TABLES_DIR / f"{stem}.csv").unlink(missing_ok=True)  # of an earlier report

    def include(pngs: list[Path], alt: str) -> None:
        for png in pngs:
            rel = png.relative_to(out).as_posix()
            parts.extend(
                [
                    f"![{alt}]({rel})",
                    "",
                    f"(PDF: `{png.with_suffix('.pdf').relative_to(out).as_posix()}`)",
                    "",
                ]
            )

    parts += ["## Study", "", *study_record.study_lines(study_run, study_record.backend_setup(study)), ""]
    section(
        "Uncertain parameters",
        "parameters",
        (
            study_record.parameter_table(study_run),
            "As given in [parameters]; units as the backend takes them.",
        ),
        level="###",
    )
    section(
        "Methods",
        "methods",
        (
            study_record.method_table(study_run),
            "Settings as given in [[methods]], then the defaults in effect.",
        ),
        level="###",
    )

    section(numbered("Runs and computation time", "Table III"), "timing", tables.timing_table(study_run))
    section("Failed runs", "failures", tables.failures_table(study_run))
    optional(
        "Orientation and wheel slip (Table IV)",
        "orientation_slip",
        tables.orientation_slip_table(study_run),
        spread_suffix=" 2 sigma",
    )
    optional(
        "Final statistics of every reported output",
        "final_statistics",
        tables.final_statistics_table(study_run),
        spread_suffix=" std",
    )

    draws = figures.final_draws(study_run)
    outputs = figures.distribution_outputs(study_run)
    distribution = tables.distribution_table(study_run, draws, outputs)
    if distribution[0] is not None:
        df = distribution[0]
        levels = [c for c in df.columns if c.endswith("%")]
        # per output, enough digits that the quantiles of a narrow one (a roll of 10.0165 +- 0.0003) differ
        spread = {o: float((g[levels[-1]] - g[levels[0]]).abs().max()) / 4 for o, g in df.groupby("output")}
        resolution = [spread[o] for o in df["output"]]
        title = (
            "Distribution at the last time step"
            if tables.has_time(study_run)
            else "Distribution of the outputs"
        )
        section(title, "distribution", distribution, resolution=resolution)
        include(
            figures.write(figures.distribution_figures(study_run, draws), figures_dir, "distribution"),
            "densities",
        )

    if tables.has_position(study_run):
        section("Final position by method", "final_position", tables.final_position_table(study_run))
        optional(
            "Uncertainty of the sampled ellipses",
            "ellipse_intervals",
            tables.ellipse_intervals_table(study_run),
        )
        parts.extend(["## Paths with confidence ellipses (Figs. 6-7)", ""])
        include(figures.write(figures.paths_figures(study_run), figures_dir, "paths"), "paths")
        include(
            figures.write(figures.final_position_figures(study_run), figures_dir, "final_position"),
            "final ellipses",
        )
        from uqmob.report.map_figure import read_layers, study_map_figures  # a study on a map

        layers = read_layers(out)
        if layers is not None:
            parts.extend(["## Paths on the map", ""])
            include(
                figures.write(study_map_figures(study_run, layers), figures_dir, "map"), "paths on the map"
            )
        if study.analysis.measured_path is not None:
            section(
                "Measured path inside the ellipses",
                "measured_coverage",
                tables.measured_coverage_table(study_run),
            )

    from uqmob.report.inputs_section import section_lines as input_lines  # random fields, drawn inputs

    parts += input_lines(study_run, out, TABLES_DIR)
    from uqmob.report.hazards_section import section_lines as hazard_lines  # [[hazards]]: per method

    parts += hazard_lines(study_run, out, FIGURES_DIR, TABLES_DIR)
    optional(
        "Surrogate quality (PCE leave-one-out error)",
        "surrogate_quality",
        tables.surrogate_quality_table(study_run),
    )
    sobol = tables.sobol_table(study_run)
    if sobol[0] is not None:
        section(
            "Sobol indices at the last time step" if tables.has_time(study_run) else "Sobol indices",
            "sobol",
            sobol,
        )
        for name, run in study_run.methods.items():
            include(
                figures.write(figures.sobol_figures(name, run, study), figures_dir, f"sobol_{name}"),
                f"Sobol indices of {name}",
            )
    parts += interactions.section_lines(study_run, out, FIGURES_DIR, TABLES_DIR)  # intervals, S_ij
    parts += adaptive.section_lines(study_run, out, FIGURES_DIR, TABLES_DIR)  # LOO error against runs
    path = out / REPORT
    atomic_write_text(path, "\n".join(parts).rstrip() + "\n")
    return path
