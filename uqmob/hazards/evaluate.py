"""Hazards judged on many paths at once: first passage over time and at the end.

The paths come as plain arrays ``values[output]`` of shape ``(sample, time, ...)`` -- runs of the
true model or surrogate samples -- so one code path serves every estimator. :func:`judge` returns
each hazard's first-passage indicator over time and its margin ``max_t g`` (positive: the hazard
happened), and the union of all hazards as ``"any"``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, TIME
from uqmob.errors import UserInputError, unknown_name_message
from uqmob.hazards.kinds import Hazard


@dataclass(frozen=True)
class Verdicts:
    """Each hazard's verdict on a set of paths.

    Attributes
    ----------
    passage
        ``{name: bool array (sample, time)}``: the hazard has happened by that time.
    margin
        ``{name: float array (sample,)}``: ``max_t g``; the hazard happened where it is positive,
        and ``|margin|`` is the distance to the hazard's boundary in its own units.
    """

    passage: dict[str, np.ndarray]
    margin: dict[str, np.ndarray]

    def any_passage(self) -> np.ndarray | None:
        """The union of every hazard, over time (None without hazards)."""
        arrays = list(self.passage.values())
        if not arrays:
            return None
        out = arrays[0].copy()
        for a in arrays[1:]:
            out |= a
        return out


def judge(hazards: Sequence[Hazard], values: Mapping[str, np.ndarray], time: np.ndarray) -> Verdicts:
    """First passage and margins of every hazard that reads outputs, on the paths ``values``.

    Examples
    --------
    >>> from uqmob.hazards.kinds import Limit
    >>> v = judge([Limit("hot", output="t", above=1.0)], {"t": np.array([[0.0, 2.0, 0.0]])}, np.arange(3.0))
    >>> v.passage["hot"].tolist(), v.margin["hot"].tolist()
    ([[False, True, True]], [1.0])
    """
    passage, margin = {}, {}
    for hazard in hazards:
        if not hazard.uses_outputs:
            continue
        g = hazard.limit_state(values, time)
        passage[hazard.name] = np.logical_or.accumulate(g > 0, axis=1)
        margin[hazard.name] = g.max(axis=1)
    return Verdicts(passage, margin)


def outputs_needed(hazards: Sequence[Hazard]) -> tuple[str, ...]:
    """Every output some hazard reads, once each, in order.

    Examples
    --------
    >>> from uqmob.hazards.kinds import Limit, Obstacle
    >>> outputs_needed([Obstacle("a"), Limit("b", output="roll", above=1.0), Obstacle("c")])
    ('x', 'y', 'roll')
    """
    names: list[str] = []
    for hazard in hazards:
        for name in hazard.outputs:
            if name not in names:
                names.append(name)
    return tuple(names)


def path_arrays(runs: xr.Dataset, names: Sequence[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``({output: array (sample, time, ...)}, time)`` from a Dataset of runs.

    Examples
    --------
    >>> ds = xr.Dataset({"x": (("time", "sample"), np.zeros((3, 2)))}, coords={"time": [0.0, 1.0, 2.0]})
    >>> values, time = path_arrays(ds, ["x"])
    >>> values["x"].shape, time.tolist()
    ((2, 3), [0.0, 1.0, 2.0])
    """
    missing = [n for n in names if n not in runs]
    if missing:
        available = [str(v) for v in runs.data_vars]
        raise UserInputError("hazards: " + unknown_name_message("output", missing[0], available))
    if TIME in runs.dims:
        time = (
            np.asarray(runs[TIME].values, dtype=float) if TIME in runs.coords else np.arange(runs.sizes[TIME])
        )
    else:
        time = np.zeros(1)
    values = {}
    for name in names:
        var = runs[name]
        order = [SAMPLE] + ([TIME] if TIME in var.dims else [])
        values[name] = np.asarray(var.transpose(*order, ...).values, dtype=float)
    return values, time
