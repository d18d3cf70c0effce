"""Report: the paths and their ellipses drawn on the map the rover drove over.

A backend whose scenario has a map (a heightmap, a soil map, random soil fields) gives the runner
its layers as an :class:`xarray.Dataset` on coordinates ``x``, ``y`` [m] (stored as
:data:`MAP_FILE` in the study's folder): ``elevation`` ``(y, x)`` [m]; optionally ``soil_class``
``(y, x)`` (integer classes, the names in ``attrs["class_names"]`` as ``"1: lunar-simulant; ..."``)
and, per random field, ``<name>`` ``(y, x)``: one realisation of it (``attrs["realisation"]`` says
which). The report reads that file; it knows nothing of rovers.

The figure: a hillshade of the elevation with contour lines, the soil classes as a translucent
overlay, each method's mean path with its 95 % ellipses at a few times; a second panel shows a
field realisation when the map has one.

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
from matplotlib.colors import LightSource, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from uqmob.ellipses import ellipse_patches
from uqmob.report import style
from uqmob.store import ENGINE

#: The file a study's map layers are stored in, in its folder.
MAP_FILE = "map.nc"
#: Ellipses drawn along each path.
ELLIPSES_PER_PATH = 6


def read_layers(folder: Path) -> xr.Dataset | None:
    """The map layers stored with a study (None when its backend drove on no map)."""
    path = Path(folder) / MAP_FILE
    if not path.is_file():
        return None
    with xr.open_dataset(path, engine=ENGINE) as ds:
        return ds.load()


def _hillshade(ax: Any, layers: xr.Dataset) -> None:
    z = layers["elevation"].transpose("y", "x").values
    x, y = layers["x"].values, layers["y"].values
    dx = float(np.diff(x).mean()) if x.size > 1 else 1.0
    dy = float(np.diff(y).mean()) if y.size > 1 else 1.0
    light = LightSource(azdeg=315.0, altdeg=45.0)
    # y increases upward in the axes: flip rows so the light falls as on a map
    shade = light.hillshade(z[::-1], vert_exag=1.0, dx=dx, dy=dy)
    extent = (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)
    ax.imshow(shade, cmap="gray", extent=extent, origin="upper", vmin=0.0, vmax=1.0, interpolation="bilinear")
    span = float(np.nanmax(z) - np.nanmin(z))
    if span > 0:
        levels = np.linspace(np.nanmin(z), np.nanmax(z), 12)[1:-1]
        cs = ax.contour(x, y, z, levels=levels, colors="0.25", linewidths=0.4, alpha=0.8)
        ax.clabel(cs, cs.levels[::2], fontsize=5.5, fmt="%.2g m")


def _soil_overlay(ax: Any, layers: xr.Dataset) -> list[Any]:
    if "soil_class" not in layers:
        return []
    classes = layers["soil_class"].transpose("y", "x").values
    found = np.unique(classes[np.isfinite(classes)]).astype(int)
    if found.size < 2:
        return []
    names = dict(
        part.split(": ", 1)
        for part in str(layers["soil_class"].attrs.get("class_names", "")).split("; ")
        if ": " in part
    )
    index = np.searchsorted(found, np.nan_to_num(classes, nan=found[0]).astype(int))
    palette = ListedColormap([style.colour(3 + i) for i in range(found.size)])
    x, y = layers["x"].values, layers["y"].values
    ax.pcolormesh(x, y, index, cmap=palette, alpha=0.28, shading="nearest", vmin=0, vmax=found.size - 1)
    return [
        Patch(
            facecolor=style.colour(3 + i), alpha=0.45, label=f"soil {c}: {names.get(str(c), '')}".rstrip(": ")
        )
        for i, c in enumerate(found)
    ]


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
        _hillshade(ax, layers)
        handles = _soil_overlay(ax, layers) + _paths(ax, paths)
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
            fig.colorbar(mesh, ax=fax, label=f"{fields[0]} [{field.attrs.get('units', '')}]", shrink=0.85)
            _paths(fax, paths)
            what = field.attrs.get("realisation", "one realisation")
            fax.set_title(f"Random field {fields[0]}: {what}")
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
