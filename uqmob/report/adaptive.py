"""Report section: adaptive designs, the worst LOO error against the number of runs.

For every PCE method with ``target_loo`` (:mod:`uqmob.adaptive_runs`): one table row per round
(runs, worst leave-one-out error at the last time step, degree) and one figure of the LOO error
against runs on a log scale, the target drawn across. Written by :func:`section_lines`; nothing
when no method is adaptive.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from uqmob.adaptive_runs import loo_history
from uqmob.store import atomic_write

FIGURE = "loo_history.png"
TABLE = "loo_history.csv"


def histories(study_run: Any) -> dict[str, Any]:
    """The LOO histories of the study's adaptive methods, by method name (file order)."""
    found = {}
    for name, run in study_run.methods.items():
        history = loo_history(run)
        if history is not None:
            found[name] = history
    return found


def history_table(found: dict[str, Any]) -> pd.DataFrame:
    """One row per method and round: runs, worst LOO error, degree, and whether it met the target."""
    rows = []
    for name, history in found.items():
        target = float(history.attrs["target_loo"])
        for runs, loo, degree in zip(
            history["runs"].values, history["loo_error"].values, history["degree"].values, strict=True
        ):
            rows.append(
                {
                    "method": name,
                    "runs": int(runs),
                    "worst LOO error": float(loo),
                    "degree": int(degree),
                    "target met": "yes" if np.isfinite(loo) and loo <= target else "no",
                }
            )
    return pd.DataFrame(rows)


def history_figure(found: dict[str, Any], path: Path) -> Path:
    """LOO error against runs for every adaptive method, each target a dashed line of its colour
    (and its ``max_runs`` a dotted one when the budget, not the target, ended the search); PNG at
    the report's resolution and PDF (:func:`uqmob.report.style.save`)."""
    from uqmob.report import style

    with style.context():
        fig = style.new_figure(style.PAGE_WIDTH_IN * 0.8, 3.6)
        ax = fig.subplots()
        for i, (name, history) in enumerate(found.items()):
            color = style.colour(i)
            runs = history["runs"].values
            loo = np.asarray(history["loo_error"].values, dtype=float)
            ax.plot(runs, loo, "o-", color=color, label=f"{name} (extension {history.attrs['extension']})")
            for x, y, degree in zip(runs, loo, history["degree"].values, strict=True):
                if np.isfinite(y):
                    ax.annotate(f"p={int(degree)}", (x, y), textcoords="offset points", xytext=(3, 4),
                                fontsize="xx-small", color=color)  # fmt: skip
            ax.axhline(float(history.attrs["target_loo"]), color=color, linestyle="--", linewidth=1.0)
            if not int(history.attrs["target_reached"]):  # the budget stopped it: show where it is
                ax.axvline(float(history.attrs["max_runs"]), color=color, linestyle=":", linewidth=1.0)
        ax.set_yscale("log")
        ax.set_xlabel("runs")
        ax.set_ylabel("worst leave-one-out error (last time step)")
        ax.set_title("Adaptive designs: LOO error against runs (dashed: target; dotted: max_runs if reached)")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
    return style.save(fig, path)


def section_lines(
    study_run: Any, out: Path, figures_dir: str = "figures", tables_dir: str = "tables"
) -> list[str]:
    """The section's Markdown lines; its figure and CSV written into ``out`` (none: no lines)."""
    from uqmob.report.markdown import markdown_table

    found = histories(study_run)
    if not found:
        (out / tables_dir / TABLE).unlink(missing_ok=True)  # of an earlier report
        return []
    table = history_table(found)
    csv = out / tables_dir / TABLE
    atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
    png = history_figure(found, out / figures_dir / FIGURE)
    outcome = []
    for name, history in found.items():
        runs, loo = int(history["runs"].values[-1]), float(history["loo_error"].values[-1])
        how = "reached" if int(history.attrs["target_reached"]) else "not reached (max_runs spent)"
        outcome.append(
            f"- {name}: target LOO {float(history.attrs['target_loo']):g} {how}: {loo:.3g} at {runs} runs "
            f"(max_runs {int(history.attrs['max_runs'])})"
        )
    return [
        "## Adaptive designs (LOO error against runs)",
        "",
        *outcome,
        "",
        markdown_table(table),
        "",
        "After every round the PCE is refitted (the degree re-chosen when max_order is set); the worst "
        "leave-one-out error over the reported outputs at the last time step decides whether to add "
        f"the next round. (CSV: `{tables_dir}/{csv.name}`)",
        "",
        f"![LOO error against runs]({figures_dir}/{png.name})",
        "",
        f"(PDF: `{figures_dir}/{png.with_suffix('.pdf').name}`)",
        "",
    ]
