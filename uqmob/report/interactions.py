"""Report section: Sobol intervals and interactions (second-order indices) at the last time step.

Lines for ``report.md``: a table of the 95 % intervals of the first and total indices of every
method that gives them (``sobol-sampling`` by bootstrap of its rows, PCE by refitting resampled
runs), and per PCE method a matrix figure of the second-order indices of each output (first-order
on the diagonal). Written by :func:`section_lines`; nothing when no method has either.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from uqmob.contract import TIME, WHEEL
from uqmob.results import PARAMETER, UnsupportedQuery
from uqmob.store import atomic_write

PARAMETER_2 = "parameter_2"


def _at_end(da: Any, study: Any) -> Any:
    if TIME in da.dims:
        da = da.isel({TIME: -1})
    if WHEEL in da.dims:
        da = da.sel({WHEEL: study.analysis.wheel or str(da[WHEEL].values[0])})
    return da


def interval_table(study_run: Any) -> pd.DataFrame | None:
    """One row per method, output and parameter: the indices and their 95 % intervals."""
    rows = []
    for name, run in study_run.methods.items():
        query = getattr(run.result, "sobol_interval_95", None)
        if query is None:
            continue
        try:
            first_iv, total_iv = query()
            first, total = run.result.sobol_first(), run.result.sobol_total()
        except UnsupportedQuery:
            continue
        for output in first_iv.data_vars:
            f, t = _at_end(first[output], study_run.study), _at_end(total[output], study_run.study)
            fi, ti = _at_end(first_iv[output], study_run.study), _at_end(total_iv[output], study_run.study)
            if set(f.dims) != {PARAMETER}:
                continue
            for p in f[PARAMETER].values:
                rows.append(
                    {
                        "method": name,
                        "output": str(output),
                        "parameter": str(p),
                        "first": float(f.sel({PARAMETER: p})),
                        "first 95 %": _bounds(fi.sel({PARAMETER: p})),
                        "total": float(t.sel({PARAMETER: p})),
                        "total 95 %": _bounds(ti.sel({PARAMETER: p})),
                    }
                )
    return pd.DataFrame(rows) if rows else None


def _bounds(da: Any) -> str:
    low, high = (float(da.sel(bound=b)) for b in ("lower", "upper"))
    return f"[{low:.3g}, {high:.3g}]"


def interaction_figures(name: str, run: Any, study: Any, folder: Path) -> list[Path]:
    """Matrices of second-order indices (first-order on the diagonal) per output at the last step:
    every output, :data:`uqmob.report.style.PANELS_PER_PAGE` to a page, PNG and PDF each."""
    from uqmob.report import style

    query = getattr(run.result, "sobol_second", None)
    if query is None:
        return []
    second = query()
    outputs = list(second.data_vars)
    written = []
    d = second.sizes[PARAMETER]
    for page, items in enumerate(style.pages(len(outputs))):
        shown = [outputs[k] for k in items]
        cols = min(3, len(shown))
        rows = int(np.ceil(len(shown) / cols))
        size = min(style.PAGE_WIDTH_IN / cols, 1.0 + 0.45 * d)
        with style.context():
            fig = style.new_figure(size * cols + 0.8, size * rows + 0.4)
            axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
            image = None
            for ax, output in zip(axes, shown, strict=False):
                matrix = _at_end(second[output], study).transpose(PARAMETER, PARAMETER_2)
                labels = [str(v) for v in matrix[PARAMETER].values]
                image = ax.imshow(matrix.values, vmin=0.0, vmax=1.0, cmap="viridis")
                ax.grid(False)  # the style's grid would cut through the cells
                ax.set_xticks(range(d), labels, rotation=60, ha="right")
                ax.set_yticks(range(d), labels)
                for r in range(d):
                    for c in range(d):
                        value = float(matrix.values[r, c])
                        if np.isfinite(value) and value >= 0.005:
                            # dark cells get white text, bright ones black (viridis is bright above ~0.6)
                            ax.text(c, r, f"{value:.2f}", ha="center", va="center", fontsize="x-small",
                                    color="w" if value < 0.6 else "k")  # fmt: skip
                ax.set_title(str(output))
            for ax in axes[len(shown) :]:
                ax.set_visible(False)
            if image is not None:
                fig.colorbar(image, ax=axes[: len(shown)].tolist(), shrink=0.8, label="Sobol index")
            more = f" (page {page + 1})" if len(outputs) > style.PANELS_PER_PAGE else ""
            fig.suptitle(f"Second-order Sobol indices at the last time step: {name}{more}")
        written.append(style.save(fig, folder / f"{style.page_name(f'interactions_{name}', page)}.png"))
    return written


def section_lines(
    study_run: Any, out: Path, figures_dir: str = "figures", tables_dir: str = "tables"
) -> list[str]:
    """The section's Markdown lines; its figures and CSV written into ``out``."""
    from uqmob.report.markdown import markdown_table

    lines: list[str] = []
    table = interval_table(study_run)
    if table is not None:
        csv = out / tables_dir / "sobol_intervals.csv"
        atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
        lines += [
            "## Sobol indices with 95 % intervals",
            "",
            markdown_table(table),
            "",
            "At the last time step. sobol-sampling: percentile bootstrap over the rows of Saltelli's "
            "design; PCE: percentile bootstrap refitting resampled runs on the kept terms. "
            f"(CSV: `{tables_dir}/{csv.name}`)",
            "",
        ]
    conditioning = [
        {
            "method": name,
            "runs used": run.n_runs - run.failed_runs,
            "condition number": run.result.condition_number(),
        }
        for name, run in study_run.methods.items()
        if hasattr(run.result, "condition_number")
    ]
    if conditioning:
        lines += [
            "## Design conditioning (PCE regression matrix)",
            "",
            markdown_table(pd.DataFrame(conditioning)),
            "",
            "The 2-norm condition number of the matrix of the kept terms at the successful runs: near 1 "
            "for a well-spread design; above about 1e6 the runs determine some coefficients poorly (the "
            "runs given to `uqmob fit` need follow no design). The LOO error is in the surrogate quality "
            "table.",
            "",
        ]
    figures = []
    for name, run in study_run.methods.items():
        for png in interaction_figures(name, run, study_run.study, out / figures_dir):
            figures += [f"![Interactions of {name}]({figures_dir}/{png.name})", ""]
    if figures:
        lines += [
            "## Interactions (second-order Sobol indices)",
            "",
            "S_ij: the share of variance of the terms that depend on exactly inputs i and j, from the PCE "
            "coefficients; the diagonal holds the first-order indices S_i.",
            "",
            *figures,
        ]
    return lines
