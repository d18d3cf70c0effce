"""Assemble ``report.md`` from the tables and figures."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from uqmob.report import figures, interactions, study_record, tables
from uqmob.store import atomic_write, atomic_write_text

REPORT = "report.md"
FIGURES_DIR = "figures"
TABLES_DIR = "tables"


def markdown_table(df: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table; floats with 4 significant digits.

    Examples
    --------
    >>> print(markdown_table(pd.DataFrame({"a": [1.23456], "b": ["x"]})))
    | a | b |
    |---|---|
    | 1.235 | x |
    """
    header = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    lines = [header, rule]
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "NaN" if math.isnan(value) else f"{value:.4g}"
    return str(value)


#: The paper whose table and figure numbers the report's sections carry.
PAPER = (
    'Ishigami, Kewlani & Iagnemma, "Statistical Mobility Prediction for Planetary Surface '
    'Exploration Rovers in Uncertain Terrain"'
)


def write_report(study_run: Any) -> Path:
    """Write ``report.md``, ``figures/*.png`` and ``tables/*.csv`` into the study's folder."""
    out: Path = study_run.out_dir
    (out / FIGURES_DIR).mkdir(exist_ok=True)
    (out / TABLES_DIR).mkdir(exist_ok=True)
    study = study_run.study
    parts = [f"# Study report: {study.name}", ""]
    if study.description:
        parts += [study.description, ""]
    parts += [f"Table and figure numbers refer to {PAPER}.", ""]
    warnings = tables.surrogate_warnings(study_run)
    parts += [line for warning in warnings for line in (f"> {warning}", "")]

    def section(title: str, stem: str, table: tables.Table, level: str = "##") -> None:
        df, note = table
        parts.extend([f"{level} {title}", ""])
        if df is not None:
            csv = out / TABLES_DIR / f"{stem}.csv"
            atomic_write(csv, lambda tmp: df.to_csv(tmp, index=False))
            parts.extend([markdown_table(df), "", f"{note} (CSV: `{TABLES_DIR}/{csv.name}`)", ""])
        else:
            parts.extend([f"_{note}_", ""])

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

    section("Runs and computation time (Table III)", "timing", tables.timing_table(study_run))
    section("Failed runs", "failures", tables.failures_table(study_run))
    section(
        "Orientation and wheel slip (Table IV)", "orientation_slip", tables.orientation_slip_table(study_run)
    )
    section("Final position by method", "final_position", tables.final_position_table(study_run))

    parts.extend(["## Paths with confidence ellipses (Figs. 6-7)", ""])
    png = figures.paths_figure(study_run, _figure_path(out, "paths"))
    if png is None:
        parts.extend(["_Paths omitted: the reported outputs lack x and y._", ""])
    else:
        parts.extend([f"![paths]({FIGURES_DIR}/paths.png)", ""])
    section(
        "Measured path inside the ellipses", "measured_coverage", tables.measured_coverage_table(study_run)
    )

    section(
        "Surrogate quality (PCE leave-one-out error)",
        "surrogate_quality",
        tables.surrogate_quality_table(study_run),
    )
    section("Sobol indices at the last time step", "sobol", tables.sobol_table(study_run))
    drawn = False
    for name, run in study_run.methods.items():
        png = figures.sobol_figure(name, run, study, _figure_path(out, f"sobol_{name}"))
        if png is not None:
            parts.extend([f"![Sobol indices of {name}]({FIGURES_DIR}/sobol_{name}.png)", ""])
            drawn = True
    if not drawn:
        parts.extend(["_Sobol indices over time omitted: no PCE method with time-dependent outputs._", ""])
    parts += interactions.section_lines(study_run, out, FIGURES_DIR, TABLES_DIR)  # intervals, S_ij

    section(
        "Final statistics of every reported output",
        "final_statistics",
        tables.final_statistics_table(study_run),
    )
    path = out / REPORT
    atomic_write_text(path, "\n".join(parts).rstrip() + "\n")
    return path


def _figure_path(out: Path, stem: str) -> Path:
    """Where figure ``stem`` goes."""
    return out / FIGURES_DIR / f"{stem}.png"
