"""Compare finished studies side by side: the same study run on two backends, or two soils, ...

``uqmob compare DIR_A DIR_B [...] --out DIR`` reads each result store (no backend needed), and for
every method name the studies share writes into ``DIR/compare.md``

- at its top, what differs between the studies (backend, options, scenario, parameters, seed,
  method settings), so a reader sees at once whether they compare like for like;
- the mean paths with their confidence ellipses overlaid, one colour per study;
- the final mean position, its distance from the first study's, and the final ellipses;
- the final mean and std of every output the studies share,

with ``DIR/figures/compare_paths.png`` (and ``.pdf``) and ``DIR/tables/compare_*.csv``. A Monte
Carlo or LHS method's numbers carry their standard errors, so a difference can be told from
sampling noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from uqmob.contract import TIME, WHEEL
from uqmob.ellipses import ellipse_patches
from uqmob.errors import UserInputError
from uqmob.report import study_record, style
from uqmob.report.figures import _label, _steps
from uqmob.report.markdown import FIGURES_DIR, TABLES_DIR, markdown_table
from uqmob.report.tables import SE_NOTE, centre_standard_error, final_ellipses, has_position, standard_errors
from uqmob.store import atomic_write, atomic_write_text

COMPARE = "compare.md"


def label(study_run: Any) -> str:
    """How a study is named in the comparison: its name and backend."""
    return f"{study_run.study.name} ({study_run.study.backend})"


def shared_methods(study_runs: Sequence[Any]) -> list[str]:
    """Method names present in every study, in the first study's order."""
    names = [set(r.methods) for r in study_runs]
    return [m for m in study_runs[0].methods if all(m in n for n in names)]


def _final_value(da: Any, wheel: str | None) -> float:
    if WHEEL in da.dims:
        da = da.sel({WHEEL: wheel}) if wheel is not None else da.isel({WHEEL: 0})
    if TIME in da.dims:
        da = da.isel({TIME: -1})
    return float(da)


def final_position_comparison(study_runs: Sequence[Any], methods: Sequence[str]) -> pd.DataFrame:
    """Final mean position and ellipses of every study and shared method; distance to the first study."""
    probabilities = sorted(study_runs[0].study.analysis.ellipse_probabilities)
    rows = []
    for method in methods:
        first_xy = None
        first_se = centre_standard_error(study_runs[0].methods[method])
        for run in study_runs:
            result = run.methods[method].result
            mean = result.mean()
            x, y = _final_value(mean["x"], None), _final_value(mean["y"], None)
            first_xy = first_xy or (x, y)
            row: dict[str, Any] = {
                "method": method,
                "study": label(run),
                "runs": run.methods[method].n_runs,
                "mean x [m]": x,
                "mean y [m]": y,
                "distance to first [m]": math.hypot(x - first_xy[0], y - first_xy[1]),
                "first's mean s.e. [m]": first_se,
                "own mean s.e. [m]": centre_standard_error(run.methods[method]),
            }
            ellipses = final_ellipses(run.methods[method], tuple(probabilities))
            for p in probabilities:
                e = ellipses.sel(probability=p)
                row[f"semi-major {p:g} [m]"] = float(e["semi_major"])
                row[f"semi-minor {p:g} [m]"] = float(e["semi_minor"])
                row[f"angle {p:g} [deg]"] = float(e["angle_deg"])
            rows.append(row)
    return pd.DataFrame(rows)


def final_statistics_comparison(study_runs: Sequence[Any], methods: Sequence[str]) -> pd.DataFrame:
    """Final mean and std of every output all studies report, per shared method, with its units."""
    rows = []
    wheel = study_runs[0].study.analysis.wheel
    for method in methods:
        results = [r.methods[method].result for r in study_runs]
        means = [r.mean() for r in results]
        stds = [r.std() for r in results]
        outputs = [o for o in means[0].data_vars if all(o in m for m in means)]
        for output in outputs:
            row: dict[str, Any] = {"method": method, "output": str(output)}
            if WHEEL in means[0][output].dims:
                row["output"] += f" ({wheel or str(means[0][WHEEL].values[0])})"
            units = list(dict.fromkeys(str(m[output].attrs.get("units", "")) for m in means))
            row["units"] = units[0] if len(units) == 1 else " / ".join(units) + " (differ!)"
            for run, result, mean, std in zip(study_runs, results, means, stds, strict=True):
                errors = standard_errors(result)
                row[f"{label(run)} mean"] = _final_value(mean[output], wheel)
                if errors is not None:
                    row[f"{label(run)} mean s.e."] = _final_value(errors[0][output], wheel)
                row[f"{label(run)} std"] = _final_value(std[output], wheel)
                if errors is not None:
                    row[f"{label(run)} std s.e."] = _final_value(errors[1][output], wheel)
            rows.append(row)
    return pd.DataFrame(rows)


NOT_SET = "(not set)"


def study_differences(
    study_runs: Sequence[Any], names: Sequence[str], methods: Sequence[str] | None = None
) -> tuple[pd.DataFrame, str]:
    """What differs between the studies' setups: one row per key whose values are not all equal.

    The setups are :func:`uqmob.report.study_record.setup_items`: backend, its options and the
    scenario, in effect when every study's backend can be asked (else as given), each parameter's
    definition, the seed and the settings of each method (of ``methods``: those compared).
    ``names`` head the study columns. Returns the table (empty when nothing differs) and how the
    options and scenario were compared.
    """
    setups = [study_record.backend_setup(r.study) for r in study_runs]
    complete = all(s.options is not None and s.scenario is not None for s in setups)
    items = [
        study_record.setup_items(run, setup if complete else None, methods)
        for run, setup in zip(study_runs, setups, strict=True)
    ]
    keys = list(dict.fromkeys(key for item in items for key in item))
    rows = []
    for what, key in keys:
        values = [item.get((what, key), NOT_SET) for item in items]
        if len(set(values)) > 1:
            rows.append({"what": what, "key": key, **dict(zip(names, values, strict=True))})
    how = (
        "backend options and scenario are compared as the backends use them, defaults filled in"
        if complete
        else "backend options and scenario are compared as given in the study files: a backend could not "
        "be asked here, so keys left to their defaults are not compared"
    )
    return pd.DataFrame(rows, columns=["what", "key", *names]), how


def paths_comparison_figure(study_runs: Sequence[Any], methods: Sequence[str], path: Path) -> Path:
    """One panel per shared method on shared axes: every study's mean path and ellipses, one colour
    each; the larger probability's ellipses solid, the smaller's dashed; one legend for all panels
    below them. Saved as PNG and PDF."""
    probabilities = sorted(study_runs[0].study.analysis.ellipse_probabilities, reverse=True)
    styles = ["-", "--", ":", "-."]
    n = len(methods)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    with style.context():
        fig = style.new_figure(style.PAGE_WIDTH_IN, 2.8 * rows + 0.3)
        axes = list(fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True).ravel())
        for ax in axes[n:]:
            ax.set_visible(False)
        units = ""
        for k, (ax, method) in enumerate(zip(axes, methods, strict=False)):
            for i, run in enumerate(study_runs):
                colour = style.colour(i)
                result = run.methods[method].result
                mean = result.mean()
                units = str(mean["x"].attrs.get("units", ""))
                ax.plot(
                    mean["x"].values.ravel(), mean["y"].values.ravel(), color=colour, lw=1.2, label=label(run)
                )
                ellipses = result.ellipses("x", "y", probabilities)
                for j, p in enumerate(probabilities):
                    e = ellipses.sel(probability=p)
                    if TIME in e.dims:
                        e = e.isel({TIME: _steps(e.sizes[TIME])})
                    for patch in ellipse_patches(e, fill=False, edgecolor=colour, lw=0.9, ls=styles[j % 4]):
                        ax.add_patch(patch)
            for j, p in enumerate(probabilities):
                ax.plot([], [], color="0.3", lw=0.9, ls=styles[j % 4], label=f"{p:.0%} ellipse")
            ax.set_title(method)
            if k >= n - cols:
                ax.set_xlabel(_label("x", units))
            if k % cols == 0:
                ax.set_ylabel(_label("y", units))
            ax.set_aspect("equal", adjustable="box")
        # one legend for every panel (the same studies and probabilities in each), below them: a
        # study's label is long, and inside a panel it would hide the paths
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncols=min(len(labels), 3))
    return style.save(fig, path)


def write_comparison(dirs: Sequence[str | Path], out_dir: str | Path) -> Path:
    """Compare the studies stored in ``dirs``; write ``out_dir/compare.md`` and its figure and tables.

    Raises
    ------
    UserInputError
        When fewer than two folders are given, one is not a result store, or the studies share no
        method.
    """
    from uqmob.runner import load_study_run

    if len(dirs) < 2:
        raise UserInputError(f"uqmob compare: give at least two result folders, got {len(dirs)}")
    study_runs = [load_study_run(d) for d in dirs]
    methods = shared_methods(study_runs)
    if not methods:
        listing = "; ".join(f"{d}: {', '.join(r.methods)}" for d, r in zip(dirs, study_runs, strict=True))
        raise UserInputError(f"uqmob compare: the studies share no method name ({listing})")
    out = Path(out_dir)
    (out / TABLES_DIR).mkdir(parents=True, exist_ok=True)
    parts = ["# Comparison of studies", ""]
    for d, run in zip(dirs, study_runs, strict=True):
        parts.append(
            f"- `{d}`: study `{run.study.name}` on backend `{run.study.backend}`, seed {run.study.seed}"
        )
    parts += ["", f"Methods in all of them: {', '.join(f'`{m}`' for m in methods)}.", ""]
    differences, how = study_differences(study_runs, [str(d) for d in dirs], methods)
    parts += ["## What differs between the studies", ""]
    if differences.empty:
        (out / TABLES_DIR / "compare_differences.csv").unlink(missing_ok=True)  # of an earlier comparison
        parts += [
            "Same backend, backend options, scenario, parameters, seed and settings of the compared methods: "
            f"a like-for-like comparison ({how}).",
            "",
        ]
    else:
        atomic_write(
            out / TABLES_DIR / "compare_differences.csv", lambda p: differences.to_csv(p, index=False)
        )
        parts += [
            markdown_table(differences),
            "",
            f"Everything not listed is the same; {how}. (CSV: `{TABLES_DIR}/compare_differences.csv`)",
            "",
        ]
    if all(has_position(r) for r in study_runs):
        figure = paths_comparison_figure(study_runs, methods, out / FIGURES_DIR / "compare_paths.png")
        position = final_position_comparison(study_runs, methods)
        atomic_write(
            out / TABLES_DIR / "compare_final_position.csv", lambda p: position.to_csv(p, index=False)
        )
        parts += [
            "## Mean paths with confidence ellipses",
            "",
            f"![paths]({figure.relative_to(out).as_posix()})",
            "",
            "## Final position",
            "",
            markdown_table(position),
            "",
            "Distances are to the first study's final mean position, method by method. Mean s.e.: the rms "
            "distance of a sampling method's final mean position from the true one, "
            "sqrt((s_x^2 + s_y^2) / n); a distance within about 2.5 s.e. of both studies is within "
            "their sampling error.",
            "",
        ]
    else:
        parts += ["_Paths omitted: not every study reports x and y._", ""]
    stats = final_statistics_comparison(study_runs, methods)
    atomic_write(out / TABLES_DIR / "compare_final_statistics.csv", lambda p: stats.to_csv(p, index=False))
    parts += ["## Final statistics of the shared outputs", "", markdown_table(stats), ""]
    if any(column.endswith(" s.e.") for column in stats.columns):
        parts += [SE_NOTE, ""]
    if not np.isfinite(stats.select_dtypes("number").to_numpy()).all():
        parts += ["NaN marks a statistic one of the methods could not compute.", ""]
    path = out / COMPARE
    atomic_write_text(path, "\n".join(parts))
    return path
