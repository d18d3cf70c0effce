"""What the hazard estimators return, and how it is written to summary.json and netCDF.

A :class:`HazardReport` holds, per hazard and for ``"any"``, every estimate made
(:class:`Estimate`) and which one is reported first. Its :meth:`~HazardReport.summary` is the
``hazards`` entry of a method in ``summary.json``::

    {NAME or "any": {"probability": p, "interval_95": [low, high],   # or "cov" (subset simulation)
                     "estimator": str, "model_runs": int, "surrogate_evaluations": int,
                     ...the estimator's own details...,
                     "estimates": {ESTIMATOR: {the same keys}, ...}}}     # every estimate made

and :meth:`~HazardReport.to_dataset` the variables stored with the method's statistics:
``hazard_probability (hazard, time)``, ``hazard_probability_interval (hazard, time, bound)`` and
``hazard_ellipse_probability (hazard, time)``, the summary as JSON in the first's ``summary`` attr.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import TIME

HAZARD = "hazard"
BOUND = "bound"
SUMMARY_ATTR = "summary"


def _number(value: float) -> float | None:
    return float(value) if value is not None and math.isfinite(float(value)) else None


@dataclass
class Estimate:
    """One estimate of one hazard's probability.

    ``over_time`` (and ``interval_over_time``, shape ``(time, 2)``) is the first-passage
    probability by each time where the estimator gives one; ``details`` holds what is particular to
    the estimator (the surrogate check's changed sides, FORM's design point, ...).
    """

    estimator: str
    probability: float
    model_runs: int
    surrogate_evaluations: int
    interval_95: tuple[float, float] | None = None
    cov: float | None = None
    over_time: np.ndarray | None = None
    interval_over_time: np.ndarray | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        entry: dict[str, Any] = {"probability": _number(self.probability)}
        if self.interval_95 is not None:
            entry["interval_95"] = [_number(self.interval_95[0]), _number(self.interval_95[1])]
        if self.cov is not None:
            entry["cov"] = _number(self.cov)
        entry.update(
            estimator=self.estimator,
            model_runs=int(self.model_runs),
            surrogate_evaluations=int(self.surrogate_evaluations),
        )
        entry.update(_json_ready(self.details))
        return entry


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return _number(float(value))
    return value


@dataclass
class HazardReport:
    """Every hazard's estimates for one method; ``chosen[name]`` names the one reported first."""

    time: np.ndarray
    estimates: dict[str, dict[str, Estimate]] = field(default_factory=dict)
    chosen: dict[str, str] = field(default_factory=dict)
    ellipse: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, name: str, estimate: Estimate, *, choose: bool = False) -> None:
        self.estimates.setdefault(name, {})[estimate.estimator] = estimate
        if choose or name not in self.chosen:
            self.chosen[name] = estimate.estimator

    def best(self, name: str) -> Estimate:
        """The estimate reported first for ``name``."""
        return self.estimates[name][self.chosen[name]]

    @property
    def names(self) -> list[str]:
        return list(self.estimates)

    def summary(self) -> dict[str, Any]:
        """The ``hazards`` entry of a method in ``summary.json`` (see the module docstring)."""
        out: dict[str, Any] = {}
        for name, estimates in self.estimates.items():
            entry = self.best(name).summary()
            entry["estimates"] = {key: e.summary() for key, e in estimates.items()}
            out[name] = entry
        return out

    def to_dataset(self) -> xr.Dataset:
        """Probability over time of each hazard (its chosen estimate, where it has one over time)."""
        names = self.names
        n_time = len(self.time)
        probability = np.full((len(names), n_time), np.nan)
        interval = np.full((len(names), n_time, 2), np.nan)
        ellipse = np.full((len(names), n_time), np.nan)
        for i, name in enumerate(names):
            series = self._series(name)
            if series is not None:
                probability[i] = series.over_time
                if series.interval_over_time is not None:
                    interval[i] = series.interval_over_time
            if name in self.ellipse:
                ellipse[i] = self.ellipse[name]
        coords = {HAZARD: np.asarray(names, dtype=str), TIME: self.time, BOUND: np.array(["lower", "upper"])}
        return xr.Dataset(
            {
                "hazard_probability": (
                    (HAZARD, TIME),
                    probability,
                    {
                        "units": "1",
                        "long_name": "probability that the hazard has happened by each time (first passage)",
                        SUMMARY_ATTR: json.dumps(self.summary(), allow_nan=False),
                    },
                ),
                "hazard_probability_interval": (
                    (HAZARD, TIME, BOUND),
                    interval,
                    {"units": "1", "long_name": "95 % interval of hazard_probability (sampling error)"},
                ),
                "hazard_ellipse_probability": (
                    (HAZARD, TIME),
                    ellipse,
                    {
                        "units": "1",
                        "long_name": "probability of being in the hazard at each time, position Gaussian",
                    },
                ),
            },
            coords=coords,
        )

    def _series(self, name: str) -> Estimate | None:
        """The chosen estimate if it has a series over time, else the first estimate that has one."""
        best = self.best(name)
        if best.over_time is not None:
            return best
        return next((e for e in self.estimates[name].values() if e.over_time is not None), None)


def summary_from_dataset(statistics: xr.Dataset | None) -> dict[str, Any] | None:
    """The ``hazards`` summary stored by :meth:`HazardReport.to_dataset` (None when there is none)."""
    if statistics is None or "hazard_probability" not in statistics:
        return None
    text = statistics["hazard_probability"].attrs.get(SUMMARY_ATTR)
    return json.loads(text) if isinstance(text, str) else None


def method_hazards_summary(run: Any) -> dict[str, Any] | None:
    """The ``hazards`` entry of a method run: from its report, else from its stored statistics.

    The one call ``uqmob.summary`` makes; None when the study declares no hazards.
    """
    report = getattr(run, "hazards", None)
    if isinstance(report, HazardReport):
        return report.summary()
    return summary_from_dataset(getattr(run, "statistics", None))


def with_hazards(statistics: xr.Dataset, report: HazardReport | None) -> xr.Dataset:
    """``statistics`` with the report's variables added (unchanged without a report)."""
    if report is None or not report.names:
        return statistics
    return xr.merge([statistics, report.to_dataset()], compat="override", join="outer")


def hazards_entry(run: Any) -> dict[str, Any]:
    """``{"hazards": ...}`` for a method's summary entry, or ``{}`` without hazards (see
    :func:`method_hazards_summary`)."""
    found = method_hazards_summary(run)
    return {} if found is None else {"hazards": found}
