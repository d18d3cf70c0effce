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
    first
        ``{name: int array (sample,)}``: the first step at which the hazard holds (``n_time``: never).
    margin
        ``{name: float array (sample,)}``: ``max_t g``; the hazard happened where it is positive,
        and ``|margin|`` is the distance to the hazard's boundary in its own units.
    n_time
        Steps of the paths.
    """

    first: dict[str, np.ndarray]
    margin: dict[str, np.ndarray]
    n_time: int

    @property
    def passage(self) -> dict[str, np.ndarray]:
        """``{name: bool array (sample, time)}``: the hazard has happened by that time."""
        steps = np.arange(self.n_time)
        return {name: steps[None, :] >= first[:, None] for name, first in self.first.items()}

    def any_first(self) -> np.ndarray | None:
        """The first step at which any hazard holds (None without hazards)."""
        arrays = list(self.first.values())
        return np.minimum.reduce(arrays) if arrays else None

    def any_passage(self) -> np.ndarray | None:
        """The union of every hazard, over time (None without hazards)."""
        first = self.any_first()
        return None if first is None else np.arange(self.n_time)[None, :] >= first[:, None]


def passage_counts(first: np.ndarray, n_time: int) -> np.ndarray:
    """How many paths have met the hazard by each step, from their first steps.

    Examples
    --------
    >>> passage_counts(np.array([0, 2, 3, 3]), 3).tolist()  # 3 = never, on a 3-step grid
    [1, 1, 2]
    """
    return np.cumsum(np.bincount(first, minlength=n_time + 1)[:n_time])


def judge(hazards: Sequence[Hazard], values: Mapping[str, np.ndarray], time: np.ndarray) -> Verdicts:
    """First passage and margins of every hazard that reads outputs, on the paths ``values``.

    Examples
    --------
    >>> from uqmob.hazards.kinds import Limit
    >>> v = judge([Limit("hot", output="t", above=1.0)], {"t": np.array([[0.0, 2.0, 0.0]])}, np.arange(3.0))
    >>> v.passage["hot"].tolist(), v.margin["hot"].tolist()
    ([[False, True, True]], [1.0])
    """
    first, margin = {}, {}
    for hazard in hazards:
        if not hazard.uses_outputs:
            continue
        first[hazard.name], margin[hazard.name] = hazard.verdict(values, time)
    return Verdicts(first, margin, len(time))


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
