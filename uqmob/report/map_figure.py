"""Report: the paths and their ellipses drawn on the map the rover drove over.

A backend whose scenario has a map (a heightmap, a soil map, random soil fields) gives the runner
its layers as an :class:`xarray.Dataset` on coordinates ``x``, ``y`` [m] (stored as
:data:`uqmob.study_map.MAP_FILE` in the study's folder): ``elevation`` ``(y, x)`` [m]; optionally
``soil_class`` ``(y, x)`` (integer classes, their names in ``attrs["class_names"]`` as
``"1: lunar-simulant; ..."``)
and, per random field, ``<name>`` ``(y, x)``: one realisation of it (``attrs["realisation"]`` says
which). The report reads that file; it knows nothing of rovers.

The figure: the elevation in colour, shaded by a light from the north-west, with its colour bar;
every soil class but the most common (the background) filled and outlined; each method's mean
path with its 95 % ellipses at a few times, framed with a margin; a second panel shows a field
realisation when the map has one.

Examples
--------
>>> x = np.linspace(0.0, 4.0, 41); y = np.linspace(-1.0, 1.0, 21)
>>> layers = xr.Dataset(
...     {"elevation": (("y", "x"), 0.1 * np.sin(x)[None, :] + 0.0 * y[:, None], {"units": "m"})},
...     coords={"x": x, "y": y},
... )
>>> path = xr.Dataset({"x": ("time", [0.0, 1.0, 2.0]), "y": ("time", [0.0, 0.1, 0.2])})
>>> [ax.get_title() for fig in map_figures(layers, {"mc": (path, None)}) for ax in fig.axes][:1]
['Paths on the terrain map']
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LightSource, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from uqmob.ellipses import ellipse_patches
from uqmob.report import style
from uqmob.store import ENGINE
from uqmob.study_map import MAP_FILE

#: Ellipses drawn along each path.
ELLIPSES_PER_PATH = 6


def read_layers(folder: Path) -> xr.Dataset | None:
    """The map layers stored with a study (None when its backend drove on no map)."""
    path = Path(folder) / MAP_FILE
    if not path.is_file():
        return None
    with xr.open_dataset(path, engine=ENGINE) as ds:
        return ds.load()


def _hillshade(ax: Any, fig: Figure, layers: xr.Dataset) -> None:
    """The elevation as colours shaded by a light from the north-west, with its colour bar."""
    z = layers["elevation"].transpose("y", "x").values
    x, y = layers["x"].values, layers["y"].values
    dx = float(np.diff(x).mean()) if x.size > 1 else 1.0
    dy = float(np.diff(y).mean()) if y.size > 1 else 1.0
    low, high = float(np.nanmin(z)), float(np.nanmax(z))
    norm = Normalize(low, high if high > low else low + 1.0)
    cmap = colormaps["gist_earth"]
    light = LightSource(azdeg=315.0, altdeg=45.0)
    # rows flipped: image row 0 is the top (largest y) of the map
    rgb = light.shade(z[::-1], cmap=cmap, norm=norm, blend_mode="soft", vert_exag=1.0, dx=dx, dy=dy)
    extent = (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)
    ax.imshow(rgb, extent=extent, origin="upper", interpolation="bilinear")
    fig.colorbar(ScalarMappable(norm, cmap), ax=ax, label="elevation [m]", shrink=0.85)


def _class_names(layers: xr.Dataset) -> dict[str, str]:
    text = str(layers["soil_class"].attrs.get("class_names", ""))
    return dict(part.split(": ", 1) for part in text.split("; ") if ": " in part)


def _soil_overlay(ax: Any, layers: xr.Dataset) -> list[Any]:
    """Every soil class but the most common filled and outlined (the common one is the background)."""
    if "soil_class" not in layers:
        return []
    classes = layers["soil_class"].transpose("y", "x").values.astype(float)
    found, counts = np.unique(classes[np.isfinite(classes)], return_counts=True)
    if found.size < 2:
        return []
    names = _class_names(layers)
    background = found[np.argmax(counts)]
    x, y = layers["x"].values, layers["y"].values
    handles: list[Any] = []
    for i, c in enumerate(found):
        label = f"soil {int(c)}" + (f": {names[str(int(c))]}" if str(int(c)) in names else "")
        if c == background:
            handles.append(Patch(facecolor="none", edgecolor="0.4", label=f"{label} (elsewhere)"))
            continue
        colour = style.colour(3 + i)
        inside = (classes == c).astype(float)
        ax.contourf(x, y, inside, levels=[0.5, 1.5], colors=[colour], alpha=0.35)
        ax.contour(x, y, inside, levels=[0.5], colors=[colour], linewidths=1.0)
        handles.append(Patch(facecolor=colour, edgecolor=colour, alpha=0.5, label=label))
    return handles


def _zoom(ax: Any, layers: xr.Dataset, paths: Mapping[str, tuple[xr.Dataset, xr.Dataset | None]]) -> None:
    """Frame the paths and their ellipses with a margin (the map around them stays in view)."""
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    for mean, ellipses in paths.values():
        xs.append(np.ravel(mean["x"].values))
        ys.append(np.ravel(mean["y"].values))
        if ellipses is not None:
            a = np.ravel(ellipses["semi_major"].values)
            xs += [np.ravel(ellipses["center_x"].values) + s * a for s in (-1, 1)]
            ys += [np.ravel(ellipses["center_y"].values) + s * a for s in (-1, 1)]
    if not xs:
        return
    x, y = np.concatenate(xs), np.concatenate(ys)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if not x.size:
        return
    span = max(float(np.ptp(x)), float(np.ptp(y)), 1.0)
    pad = max(0.5 * span, 2.0)
    mx, my = layers["x"].values, layers["y"].values
    ax.set_xlim(max(x.min() - pad, mx[0]), min(x.max() + pad, mx[-1]))
    ax.set_ylim(max(y.min() - pad, my[0]), min(y.max() + pad, my[-1]))


def _paths(ax: Any, paths: Mapping[str, tuple[xr.Dataset, xr.Dataset | None]]) -> list[Any]:
    handles: list[Any] = []
    for i, (name, (mean, ellipses)) in enumerate(paths.items()):
        c = style.colour(i)
        if ellipses is not None:
            e = ellipses
            if "time" in e.dims:
                picks = np.unique(np.linspace(0, e.sizes["time"] - 1, ELLIPSES_PER_PATH).round().astype(int))
                e = e.isel(time=picks)
            for patch in ellipse_patches(e, fill=False, edgecolor=c, lw=0.8, ls=style.linestyle(i)):
                ax.add_patch(patch)
        ax.plot(mean["x"].values.ravel(), mean["y"].values.ravel(), color=c, lw=1.1, ls=style.linestyle(i))
        handles.append(
            Line2D([], [], color=c, ls=style.linestyle(i), label=f"{name}: mean path, 95 % ellipses")
        )
    return handles


def map_figures(
    layers: xr.Dataset, paths: Mapping[str, tuple[xr.Dataset, xr.Dataset | None]]
) -> list[Figure]:
    """The map with every method's mean path and ellipses (``paths[name] = (mean, ellipses_95)``).

    ``mean`` holds ``x``, ``y`` over time; ``ellipses_95`` is :meth:`uqmob.results.Result.ellipses`
    at one probability (or None).
    """
    fields = [str(v) for v in layers.data_vars if v not in ("elevation", "soil_class")]
    with style.context():
        panels = 1 + (1 if fields else 0)
        fig = style.new_figure(style.PAGE_WIDTH_IN, 3.2 * panels)
        axes = list(np.atleast_1d(fig.subplots(panels, 1, squeeze=False).ravel()))
        ax = axes[0]
        _hillshade(ax, fig, layers)
        handles = _soil_overlay(ax, layers) + _paths(ax, paths)
        _zoom(ax, layers, paths)
        ax.set_title("Paths on the terrain map")
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        if handles:
            ax.legend(handles=handles, loc="best")
        if fields:
            fax = axes[1]
            field = layers[fields[0]].transpose("y", "x")
            mesh = fax.pcolormesh(
                layers["x"].values, layers["y"].values, field.values, shading="nearest", cmap="cividis"
            )
            name = fields[0].removesuffix("_example")
            fig.colorbar(mesh, ax=fax, label=f"{name} [{field.attrs.get('units', '')}]", shrink=0.85)
            _paths(fax, paths)
            _zoom(fax, layers, paths)
            what = field.attrs.get("realisation", field.attrs.get("long_name", "one realisation"))
            fax.set_title(f"Random field {name}: {what}")
            fax.set_aspect("equal", adjustable="box")
            fax.set_xlabel("x [m]")
            fax.set_ylabel("y [m]")
    return [fig]


def study_map_figures(study_run: Any, layers: xr.Dataset) -> list[Figure]:
    """:func:`map_figures` for a stored study: every method's mean path and 95 % ellipses."""
    paths: dict[str, tuple[xr.Dataset, xr.Dataset | None]] = {}
    for name, run in study_run.methods.items():
        try:
            mean = run.result.mean()
            ellipses = run.result.ellipses("x", "y", [0.95]).isel(probability=0)
        except Exception:  # a method without a position (no x, y): nothing to draw for it
            continue
        paths[name] = (mean, ellipses)
    return map_figures(layers, paths)
