"""The report's figures (PNG, matplotlib's Agg canvas; no display needed).

Figures are drawn on :class:`matplotlib.figure.Figure` objects directly, never through
``pyplot``, so drawing them keeps no global state and needs no GUI backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from uqmob.contract import TIME, WHEEL
from uqmob.ellipses import ellipse_patches
from uqmob.report.tables import chosen_wheel, has_position, measured_path
from uqmob.results import PARAMETER, UnsupportedQuery
from uqmob.store import atomic_write

#: Ellipses drawn along a path (evenly spaced in time, the last step always included).
ELLIPSES_PER_PATH = 8
#: At most this many outputs get a Sobol-over-time panel.
MAX_SOBOL_PANELS = 9


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight"))
    return path


def _steps(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, ELLIPSES_PER_PATH)).round().astype(int))


def paths_figure(study_run: Any, path: Path) -> Path | None:
    """Fig. 6/7: each method's mean path with its confidence ellipses and the measured path."""
    if not has_position(study_run):
        return None
    study = study_run.study
    measured = measured_path(study)
    probabilities = sorted(study.analysis.ellipse_probabilities)
    n = len(study_run.methods)
    fig = Figure(figsize=(4.6 * n, 4.4), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    shades = np.linspace(0.0, 0.6, len(probabilities))
    for ax, (name, run) in zip(axes, study_run.methods.items(), strict=True):
        ellipses = run.result.ellipses("x", "y", probabilities)
        mean = run.result.mean()
        ax.plot(
            mean["x"].values.ravel(),
            mean["y"].values.ravel(),
            color="0.45",
            lw=1.5,
            label="predicted mean path",
        )
        for shade, p in zip(shades, probabilities, strict=True):
            e = ellipses.sel(probability=p)
            if TIME in e.dims:
                e = e.isel({TIME: _steps(e.sizes[TIME])})
            colour = str(shade)
            for patch in ellipse_patches(e, fill=False, edgecolor=colour, lw=1.0):
                ax.add_patch(patch)
            ax.plot([], [], color=colour, lw=1.0, label=f"P = {p:.0%} ellipse")
        if measured is not None:
            ax.plot(measured["x"], measured["y"], color="black", lw=1.8, label="measured path")
        ax.set_title(f"{name} ({run.kind}, {run.n_runs} runs)")
        ax.set_xlabel(f"x [{mean['x'].attrs.get('units', '')}]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(
        f"y [{study_run.methods[next(iter(study_run.methods))].result.mean()['y'].attrs.get('units', '')}]"
    )
    axes[0].legend(fontsize="small", loc="best")
    return _save(fig, path)


def sobol_figure(name: str, run: Any, study: Any, path: Path) -> Path | None:
    """First (solid) and total (dashed) Sobol indices over time, one panel per output."""
    try:
        first, total = run.result.sobol_first(), run.result.sobol_total()
    except UnsupportedQuery:
        return None
    outputs = [o for o in first.data_vars if TIME in first[o].dims][:MAX_SOBOL_PANELS]
    if not outputs:
        return None
    cols = min(3, len(outputs))
    rows = int(np.ceil(len(outputs) / cols))
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    for ax, output in zip(axes, outputs, strict=False):
        f, t = first[output], total[output]
        wheel = chosen_wheel(study, f)
        if wheel is not None:
            f, t = f.sel({WHEEL: wheel}), t.sel({WHEEL: wheel})
        for i, parameter in enumerate(f[PARAMETER].values):
            colour = f"C{i}"
            times = f[TIME].values
            ax.plot(times, f.sel({PARAMETER: parameter}).values, color=colour, label=f"{parameter} first")
            ax.plot(
                times, t.sel({PARAMETER: parameter}).values, color=colour, ls="--", label=f"{parameter} total"
            )
        ax.set_title(f"{output}" + (f" ({wheel})" if wheel else ""), fontsize="medium")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.set_xlabel(f"time [{_time_units(f)}]")
    for ax in axes[len(outputs) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize="x-small")
    fig.suptitle(f"Sobol indices over time: {name}")
    return _save(fig, path)


def _time_units(da: xr.DataArray) -> str:
    return str(da[TIME].attrs.get("units", "")) if TIME in da.coords else ""
