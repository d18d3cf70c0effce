"""The map a study's backend drove on, stored with the study for the report's map figure.

A backend whose scenario has a map offers ``map_layers(scenario) -> xarray.Dataset | None``
(layers on coordinates ``x``, ``y`` [m]: ``elevation`` and optionally ``soil_class`` and field
realisations; see :mod:`uqmob.report.map_figure`). The runner stores them as ``DIR/map/layers.nc`` once
per study; the report reads that file and never asks the backend. A backend without the method,
or a scenario without a map, writes nothing.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uqmob.store import ENGINE, atomic_write

#: The file a study's map layers are stored in, in its folder (in a folder of its own: the
#: study folder's ``*.nc`` files are its methods'). Defined here, not in the report, so that the
#: runner writing it does not import matplotlib.
MAP_FILE = "map/layers.nc"


def write_map_layers(backend: Any, scenario: Mapping[str, Any], out_dir: str | Path) -> Path | None:
    """Store ``backend.map_layers(scenario)`` as ``out_dir/map/layers.nc``; its path (None: no map).

    A map the backend cannot give is a warning, never a failed study: the runs do not depend on it.

    Examples
    --------
    >>> import tempfile
    >>> class Plane:
    ...     def map_layers(self, scenario):
    ...         return None
    >>> write_map_layers(Plane(), {}, tempfile.mkdtemp()) is None
    True
    """
    layers_of = getattr(backend, "map_layers", None)
    if not callable(layers_of):
        return None
    try:
        layers = layers_of(dict(scenario))
    except Exception as exc:  # the figure is at stake, not the results
        warnings.warn(f"the backend's map could not be stored for the report: {exc}", stacklevel=2)
        return None
    if layers is None:
        return None
    path = Path(out_dir) / MAP_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda tmp: layers.to_netcdf(tmp, engine=ENGINE))
    return path
