"""The report's figures, each as a PNG (200 dpi) and a PDF, in the look of :mod:`uqmob.report.style`.

- ``paths``: each method's mean path with its 68 % and 95 % confidence ellipses (Figs. 6-7), one
  panel per method on shared axes, and the measured path;
- ``final_position``: the final ellipses of every method in the frame of the reference method's
  95 % ellipse, the across-track axis drawn to its own scale (stated on the figure), so an
  ellipse 60 times longer than wide is still an ellipse, with the reference's runs;
- ``sobol_<method>``: first-order and total Sobol indices of every output of a PCE, over time
  (or as bars for an output without time), over as many pages as the outputs need;
- ``distribution``: the density of every output at the last time step, per method (a kernel
  density estimate of the runs, or of the PCE's surrogate samples).

Builders (``*_figures``) return :class:`matplotlib.figure.Figure` objects (tests read their axis
titles); :func:`write` saves them. Figures are drawn without ``pyplot``: no global state, no GUI.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch
from matplotlib.ticker import MaxNLocator

from uqmob.contract import TIME, WHEEL
from uqmob.ellipses import ellipse_patches
from uqmob.report import style, tables
from uqmob.report.tables import chosen_wheel, has_position, measured_path, reference_method
from uqmob.results import PARAMETER, UnsupportedQuery

#: Ellipses drawn along a path (evenly spaced in time, the last step always included).
ELLIPSES_PER_PATH = 8
#: At most this many samples go into a density estimate (a PCE's draws are thinned to it).
KDE_SAMPLES = 20_000
#: How the two ellipse probabilities are told apart in the paths figure: the larger sky blue,
#: solid and light, the smaller dark blue, dashed and darker, drawn on top (by rank, for any
#: probabilities): where ellipses are thin as lines, the colour still tells them apart.
ELLIPSE_LOOKS = (
    {"ls": "-", "alpha": 0.35, "lw": 0.8, "colour": style.OKABE_ITO[5]},
    {"ls": "--", "alpha": 0.6, "lw": 0.9, "colour": style.OKABE_ITO[0]},
)


def _steps(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, ELLIPSES_PER_PATH)).round().astype(int))


def _look(rank_from_largest: int) -> dict[str, Any]:
    return ELLIPSE_LOOKS[min(rank_from_largest, len(ELLIPSE_LOOKS) - 1)]


def write(figures: Sequence[Figure], out_dir: Path, stem: str) -> list[Path]:
    """Save each page as ``stem.png``/``.pdf``, ``stem-2.png``/``.pdf``, ...; return the PNG paths.

    Pages beyond these left by an earlier report of more outputs are removed, so the folder holds
    what the report shows.
    """
    written = [style.save(fig, out_dir / f"{style.page_name(stem, i)}.png") for i, fig in enumerate(figures)]
    for old in out_dir.glob(f"{stem}-*.*") if out_dir.is_dir() else ():
        page = old.stem[len(stem) + 1 :]
        if old.suffix in (".png", ".pdf") and page.isdigit() and int(page) > len(figures):
            old.unlink(missing_ok=True)
    return written


def _units(da: xr.DataArray) -> str:
    return str(da.attrs.get("units", ""))


def _label(name: str, units: str) -> str:
    return f"{name} [{units}]" if units and units != "1" else name


def _time_units(da: xr.DataArray) -> str:
    return str(da[TIME].attrs.get("units", "")) if TIME in da.coords else ""


def _grid(n_panels: int, cols: int, panel_height_in: float) -> tuple[Figure, list[Axes]]:
    rows = int(np.ceil(n_panels / cols))
    fig = style.new_figure(style.PAGE_WIDTH_IN, panel_height_in * rows + 0.3)
    axes = list(np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel())
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig, axes[:n_panels]


# -- paths with ellipses (Figs. 6-7) ------------------------------------------------------------------
def _elongation(study_run: Any) -> float:
    """The largest ratio of semi-major to semi-minor axis among the drawn final ellipses."""
    ratios = []
    for run in study_run.methods.values():
        every = study_run.study.analysis.ellipse_probabilities
        e = tables.position_ellipses(run.result, max(every), among=every)
        e = e.isel({TIME: -1}) if TIME in e.dims else e
        major, minor = float(e.semi_major.max()), float(e.semi_minor.max())
        ratios.append(major / minor if minor > 0 else np.inf)
    return max(ratios) if ratios else 1.0


def paths_figures(study_run: Any) -> list[Figure]:
    """Fig. 6/7: each method's mean path with its ellipses and the measured path, shared axes."""
    if not has_position(study_run):
        return []
    study = study_run.study
    measured = measured_path(study)
    probabilities = sorted(study.analysis.ellipse_probabilities, reverse=True)
    n = len(study_run.methods)
    cols = min(n, 3)
    with style.context():
        rows = int(np.ceil(n / cols))
        fig = style.new_figure(style.PAGE_WIDTH_IN, 2.7 * rows + 0.5)
        grid = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
        axes = list(grid.ravel())
        for ax in axes[n:]:
            ax.set_visible(False)
        units = ""
        for i, (ax, (name, run)) in enumerate(zip(axes, study_run.methods.items(), strict=False)):
            ellipses = tables.position_ellipses(run.result, probabilities)
            mean = run.result.mean()
            units = _units(mean["x"])
            handles: list[Any] = []
            for rank, p in enumerate(probabilities):
                e = ellipses.sel(probability=p)
                if TIME in e.dims:
                    e = e.isel({TIME: _steps(e.sizes[TIME])})
                look = _look(rank)
                c = look["colour"]
                for patch in ellipse_patches(e, facecolor=c, edgecolor=c, alpha=look["alpha"], lw=0):
                    ax.add_patch(patch)
                for patch in ellipse_patches(e, fill=False, edgecolor=c, ls=look["ls"], lw=look["lw"]):
                    ax.add_patch(patch)
                handles.append(
                    Patch(
                        facecolor=c,
                        edgecolor=c,
                        alpha=look["alpha"] + 0.2,
                        ls=look["ls"],
                        label=f"{p:.0%} ellipse",
                    )
                )
            (line,) = ax.plot(
                mean["x"].values.ravel(), mean["y"].values.ravel(), color="black", lw=0.9, label="mean path"
            )
            handles.insert(0, line)
            if measured is not None:
                (m,) = ax.plot(
                    measured["x"],
                    measured["y"],
                    color=style.colour(1),
                    lw=1.2,
                    ls="-.",
                    label="measured path",
                )
                handles.append(m)
            ax.set_title(f"{name} ({run.kind}, {run.n_runs} runs)")
            ax.set_aspect("equal", adjustable="box")
            ax.legend(handles=handles, loc="best")
            if i % cols == 0:
                ax.set_ylabel(_label("y", units))
            if i >= n - cols:
                ax.set_xlabel(_label("x", units))
        ratio = _elongation(study_run)
        if ratio > 5:
            fig.supxlabel(  # inside the layout (a note below the figure would widen its box)
                (
                    f"The ellipses are up to {ratio:.0f} times longer than wide"
                    if np.isfinite(ratio)
                    else "Some ellipses have no width (an output that does not vary)"
                )
                + "; the final ones, with the minor axis drawn to its own scale, are in the final-position "
                "figure.",
                fontsize=6.5,
                style="italic",
            )
    return [fig]


# -- final ellipses in the frame of the reference's major axis -------------------------------------------
def final_position_figures(study_run: Any) -> list[Figure]:
    """The final ellipses of every method, along and across the reference's major axis, own scales."""
    if not has_position(study_run):
        return []
    study = study_run.study
    probabilities = sorted(study.analysis.ellipse_probabilities, reverse=True)
    ref = reference_method(study_run) or next(iter(study_run.methods))
    finals = {}
    for name, run in study_run.methods.items():
        e = tables.position_ellipses(run.result, probabilities)
        finals[name] = e.isel({TIME: -1}) if TIME in e.dims else e
    frame = finals[ref].sel(probability=probabilities[0])
    cx, cy = float(frame.center_x), float(frame.center_y)
    alpha = np.radians(float(frame.angle_deg))
    ca, sa = np.cos(alpha), np.sin(alpha)

    def to_frame(x: Any, y: Any) -> tuple[Any, Any]:
        dx, dy = np.asarray(x) - cx, np.asarray(y) - cy
        return dx * ca + dy * sa, -dx * sa + dy * ca

    units = _units(study_run.methods[ref].result.mean()["x"])
    with style.context():
        fig = style.new_figure(style.COLUMN_WIDTH_IN, 3.3)
        ax = fig.subplots()
        handles: list[Any] = []
        ref_run = study_run.methods[ref]
        if hasattr(ref_run.result, "samples"):
            final = ref_run.result.final_samples()
            u, v = to_frame(final["x"].values, final["y"].values)
            ax.scatter(u, v, s=3, color=style.GREY, alpha=0.6, lw=0, zorder=1)
            handles.append(Line2D([], [], marker="o", ls="", color=style.GREY, ms=2.5, label=f"{ref} runs"))
        for i, (name, e) in enumerate(finals.items()):
            c = style.colour(i)
            for rank, p in enumerate(probabilities):
                ep = e.sel(probability=p)
                u0, v0 = to_frame(float(ep.center_x), float(ep.center_y))
                look = _look(rank)
                ax.add_patch(
                    Ellipse(
                        (float(u0), float(v0)),
                        width=2 * float(ep.semi_major),
                        height=2 * float(ep.semi_minor),
                        angle=float(ep.angle_deg) - np.degrees(alpha),
                        fill=False,
                        edgecolor=c,
                        ls=look["ls"],
                        lw=1.1,
                        zorder=3,
                    )
                )
            u0, v0 = to_frame(float(e.isel(probability=0).center_x), float(e.isel(probability=0).center_y))
            ax.plot([u0], [v0], marker="+", color=c, ms=6, ls="", zorder=4)
            handles.append(Line2D([], [], color=c, label=name))
        for rank, p in enumerate(probabilities):
            handles.append(
                Line2D([], [], color="black", ls=_look(rank)["ls"], lw=1.0, label=f"{p:.0%} ellipse")
            )
        big, across = 0.0, 0.0
        for e in finals.values():  # half-extents of each outer ellipse in the frame
            ep = e.sel(probability=probabilities[0])
            u0, v0 = to_frame(float(ep.center_x), float(ep.center_y))
            theta = np.radians(float(ep.angle_deg)) - alpha
            a, b = float(ep.semi_major), float(ep.semi_minor)
            big = max(big, abs(float(u0)) + np.hypot(a * np.cos(theta), b * np.sin(theta)))
            across = max(across, abs(float(v0)) + np.hypot(a * np.sin(theta), b * np.cos(theta)))
        big, across = (big or 1.0) * 1.15, (across or big or 1.0) * 1.35
        ax.set_xlim(-big, big)
        ax.set_ylim(-across, across)
        ax.set_xlabel(_label(f"along {ref}'s {probabilities[0]:.0%} major axis", units))
        ax.set_ylabel(_label("across it", units))
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
        ax.set_title("Final ellipses, own scales")
        fig.legend(handles=handles, loc="outside lower center", ncols=3)
        fig.get_layout_engine().execute(fig)  # type: ignore[union-attr]
        box = ax.get_position()
        width_in, height_in = box.width * fig.get_figwidth(), box.height * fig.get_figheight()
        stretch = (2 * big / width_in) / (2 * across / height_in)
        ax.text(
            0.01,
            0.02,
            f"across magnified {stretch:.0f}x",
            transform=ax.transAxes,
            fontsize=6.5,
            style="italic",
        )
    return [fig]


# -- Sobol indices --------------------------------------------------------------------------------------
def _sobol_outputs(first: xr.Dataset, study: Any) -> list[tuple[str, str | None]]:
    out = []
    for output in first.data_vars:
        wheel = chosen_wheel(study, first[output])
        da = first[output].sel({WHEEL: wheel}) if wheel is not None else first[output]
        if set(da.dims) <= {PARAMETER, TIME}:
            out.append((str(output), wheel))
    return out


def _sobol_panel(ax: Axes, f: xr.DataArray, t: xr.DataArray, title: str) -> None:
    parameters = [str(p) for p in f[PARAMETER].values]
    handles: list[Any] = []
    if TIME in f.dims:
        times = f[TIME].values
        every = max(len(times) // 8, 2)  # >= 2: first and total markers alternate
        for i, parameter in enumerate(parameters):
            c = style.colour(i)
            fv, tv = f.sel({PARAMETER: parameter}).values, t.sel({PARAMETER: parameter}).values
            ax.plot(times, fv, color=c, lw=1.3, marker="o", ms=3, markevery=(0, every))
            # total on top, markers offset by half a stride: visible even where it equals first
            ax.plot(
                times,
                tv,
                color=c,
                lw=1.0,
                ls="--",
                marker="s",
                ms=3.5,
                mfc="white",
                markevery=(every // 2, every),
                zorder=3,
            )
            handles.append(Patch(color=c, label=parameter))
        ax.set_xlabel(f"time [{_time_units(f)}]" if _time_units(f) else "time")
    else:
        x = np.arange(len(parameters))
        for i, parameter in enumerate(parameters):
            c = style.colour(i)
            ax.bar(x[i] - 0.18, float(f.sel({PARAMETER: parameter})), width=0.36, color=c)
            ax.bar(
                x[i] + 0.18,
                float(t.sel({PARAMETER: parameter})),
                width=0.36,
                facecolor="white",
                edgecolor=c,
                hatch="////",
                lw=1.0,
            )
            handles.append(Patch(color=c, label=parameter))
        ax.set_xticks(x, parameters)
    if TIME in f.dims:
        handles += [
            Line2D([], [], color="black", lw=1.3, marker="o", ms=3, label="first order (filled)"),
            Line2D(
                [], [], color="black", lw=1.0, ls="--", marker="s", ms=3.5, mfc="white", label="total (open)"
            ),
        ]
    else:
        handles += [
            Patch(facecolor="black", label="first order (filled)"),
            Patch(facecolor="white", edgecolor="black", hatch="////", label="total (hatched)"),
        ]
    ax.set_ylim(-0.02, 1.05)
    ax.set_ylabel("Sobol index")
    ax.set_title(title)
    ax.legend(handles=handles, loc="best", ncols=2 if len(handles) > 4 else 1)


def sobol_figures(name: str, run: Any, study: Any) -> list[Figure]:
    """First-order (solid, filled markers) and total (dashed, open markers) Sobol indices of every
    output of one PCE, over as many pages as needed."""
    try:
        first, total = run.result.sobol_first(), run.result.sobol_total()
    except UnsupportedQuery:
        return []
    outputs = _sobol_outputs(first, study)
    figures = []
    for page in style.pages(len(outputs)):
        with style.context():
            fig, axes = _grid(len(page), min(2, len(page)), 2.3)
            for ax, k in zip(axes, page, strict=True):
                output, wheel = outputs[k]
                f, t = first[output], total[output]
                if wheel is not None:
                    f, t = f.sel({WHEEL: wheel}), t.sel({WHEEL: wheel})
                _sobol_panel(ax, f, t, output + (f" ({wheel})" if wheel else ""))
            fig.suptitle(f"Sobol indices of {name}")
        figures.append(fig)
    return figures


# -- distributions at the last time step ---------------------------------------------------------------
def distribution_outputs(study_run: Any) -> list[tuple[str, str | None]]:
    """Every reported output (``(name, wheel)``: the chosen wheel of a wheel output) with a scalar
    value at the last time step, in the first method's order."""
    first = next(iter(study_run.methods.values())).result
    mean = first.mean()
    out = []
    for output in first.output_names:
        da = mean[output]
        da = da.isel({TIME: -1}) if TIME in da.dims else da
        wheel = chosen_wheel(study_run.study, da)
        if wheel is not None:
            da = da.sel({WHEEL: wheel})
        if da.ndim == 0:
            out.append((str(output), wheel))
    return out


def final_draws(study_run: Any) -> dict[str, xr.Dataset]:
    """Each method's samples at the last time step (:meth:`uqmob.results.Result.final_samples`)."""
    draws = {}
    for name, run in study_run.methods.items():
        try:
            draws[name] = run.result.final_samples()
        except UnsupportedQuery:
            continue
    return draws


def _density(ax: Axes, values: np.ndarray, grid: np.ndarray, **line: Any) -> None:
    from scipy.stats import gaussian_kde

    values = values[np.isfinite(values)][:KDE_SAMPLES]
    if values.size < 2 or np.ptp(values) <= 1e-12 * max(abs(float(values.mean())), 1.0):
        ax.axvline(float(values.mean()) if values.size else np.nan, **line)  # no spread: a spike
        return
    ax.plot(grid, gaussian_kde(values)(grid), **line)


def distribution_figures(study_run: Any, draws: dict[str, xr.Dataset] | None = None) -> list[Figure]:
    """The density of every output at the last time step, one curve per method, paged."""
    draws = final_draws(study_run) if draws is None else draws
    outputs = distribution_outputs(study_run)
    if not draws or not outputs:
        return []
    figures = []
    for page in style.pages(len(outputs)):
        with style.context():
            fig, axes = _grid(len(page), min(2, len(page)), 2.0)
            for ax, k in zip(axes, page, strict=True):
                output, wheel = outputs[k]
                columns = {}
                for name, ds in draws.items():
                    if output in ds:
                        da = ds[output].sel({WHEEL: wheel}) if wheel is not None else ds[output]
                        columns[name] = np.asarray(da.values, dtype=float).ravel()
                finite = np.concatenate([v[np.isfinite(v)] for v in columns.values()])
                # the central 99.8 % of the pooled values: a surrogate's far tails would squeeze the rest
                lo, hi = (
                    (float(np.quantile(finite, 0.001)), float(np.quantile(finite, 0.999)))
                    if finite.size
                    else (0.0, 1.0)
                )
                pad = 0.08 * (hi - lo) or max(abs(lo), 1.0) * 0.01
                grid = np.linspace(lo - pad, hi + pad, 256)
                for i, (name, values) in enumerate(columns.items()):
                    kind = study_run.methods[name].kind
                    source = "surrogate" if kind == "pce" else "runs"
                    _density(
                        ax,
                        values,
                        grid,
                        color=style.colour(i),
                        ls=style.linestyle(i),
                        label=f"{name} ({source})",
                    )
                units = str(draws[next(iter(columns))][output].attrs.get("units", "")) if columns else ""
                title = output + (f" ({wheel})" if wheel else "")
                ax.set_title(title)
                ax.set_xlabel(_label(output, units))
                ax.set_ylabel("density")
                ax.set_ylim(bottom=0)
                ax.set_xlim(grid[0], grid[-1])
                ax.ticklabel_format(axis="x", useOffset=False)  # values as they are, not "+1.001e1"
                ax.xaxis.set_major_locator(MaxNLocator(nbins=5))  # long labels of a narrow output
                ax.legend(loc="best")
            everywhere = tables.at_the_end(study_run) == "At the last time step"
            fig.suptitle(
                "Distribution at the last time step"
                if everywhere
                else "Distribution of every output (a time series at its last step)"
            )
        figures.append(fig)
    return figures
