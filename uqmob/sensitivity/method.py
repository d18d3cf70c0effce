"""The ``sobol-sampling`` method: Sobol indices straight from the runs of Saltelli's design.

Settings: ``samples`` (the base sample size ``N``, required; runs ``N (d + 2)``), ``design``
(``"sobol"``, the default: scrambled Sobol' points, or ``"monte-carlo"``) and ``bootstrap``
(resamples behind the 95 % intervals, default 500; 0 = none). See :mod:`uqmob.sensitivity.saltelli`.

The statistics (mean, std, quantiles, ellipses) are those of the runs of the two base samples
``A`` and ``B``, treated as ``2N`` independent points: with scrambled Sobol' base samples (the
default) that is conservative, their standard errors and intervals being wider than the points'
true error. The indices use the rows whose ``d + 2`` runs all succeeded. Indices are estimated at
every time step; intervals at the last one.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE
from uqmob.errors import SimulationError
from uqmob.methods import Method
from uqmob.parameters import ParameterSpace
from uqmob.pce.fit import ColumnLayout
from uqmob.pce.statistics import deterministic
from uqmob.results import PARAMETER, SampleResult
from uqmob.sensitivity.final import final_step_layout, nested_values, percentile_interval
from uqmob.sensitivity.pce_result import interval_dataset, intervals_summary
from uqmob.sensitivity.saltelli import bootstrap_estimates, saltelli_design, sobol_estimates

#: Bootstrap resamples of the sampling estimators (setting ``bootstrap``).
DEFAULT_BOOTSTRAP = 500


class SobolSamplingMethod(Method):
    """Saltelli's design with the Saltelli 2010 (first) and Jansen (total) estimators.

    Examples
    --------
    >>> from uqmob.methods import make_method
    >>> u = {"distribution": "uniform", "lower": 0.0, "upper": 1.0}
    >>> space = ParameterSpace.from_mapping({"a": u, "b": u})
    >>> method = make_method("sobol-sampling", space, samples=1024)
    >>> method.n_runs
    4096
    >>> design = method.design(seed=0)
    >>> y = (2 * design["a"] + design["b"]).assign_attrs(units="m")
    >>> result = method.analyze(design, xr.Dataset({"y": y}))
    >>> result.sobol_total()["y"].round(2).values.tolist()
    [0.8, 0.2]
    >>> lower, upper = result.sobol_interval_95()[0]["y"].sel(parameter="a").values
    >>> bool(lower < 0.8 < upper)
    True
    """

    def __init__(self, kind: str, space: ParameterSpace, settings: dict[str, Any]) -> None:
        super().__init__(kind, space, settings)
        self.base_samples = int(settings["samples"])

    @property
    def n_runs(self) -> int:
        return self.base_samples * (self.space.dimension + 2)

    def design(self, seed: int) -> xr.Dataset:
        return saltelli_design(self.space, self.base_samples, seed, self.settings["design"])

    def analyze(self, design: xr.Dataset, outputs: xr.Dataset) -> SobolSamplingResult:
        _, ok, n_failed = self._successful(design, outputs)
        n, d = self.base_samples, self.space.dimension
        if design.sizes[SAMPLE] != n * (d + 2):
            raise SimulationError(
                f"sobol-sampling: the design has {design.sizes[SAMPLE]} samples, "
                f"not N (d + 2) = {n * (d + 2)}"
            )
        samples = np.asarray(design[SAMPLE].values)
        good = np.isin(samples, ok[SAMPLE].values).reshape(d + 2, n)
        complete = good.all(axis=0)
        if complete.sum() < 2:
            raise SimulationError(
                f"sobol-sampling: only {int(complete.sum())} of {n} rows of Saltelli's design have all "
                f"{d + 2} runs successful ({n_failed} runs failed); the estimators need at least 2"
            )
        rows = samples.reshape(d + 2, n)[:, complete].ravel()  # block order, complete rows only
        base = samples.reshape(d + 2, n)[:2].ravel()
        base = base[np.isin(base, ok[SAMPLE].values)]
        return SobolSamplingResult(
            self.space,
            ok.sel({SAMPLE: base}),
            ok.sel({SAMPLE: rows}),
            design.sizes[SAMPLE],
            n_failed,
            self.settings,
        )


class SobolSamplingResult(SampleResult):
    """Statistics of the base samples, and sampling estimates of the Sobol indices."""

    KINDS: tuple[str, ...] = ("sobol-sampling",)  # type: ignore[assignment]

    def __init__(
        self,
        space: ParameterSpace,
        base: xr.Dataset,
        saltelli_runs: xr.Dataset,
        n_runs: int,
        n_failed: int,
        settings: dict[str, Any],
    ) -> None:
        super().__init__("sobol-sampling", base, n_runs, n_failed, settings)
        self.space = space
        self.n_bootstrap = int(settings.get("bootstrap", DEFAULT_BOOTSTRAP))
        self._y, self.layout = ColumnLayout.stack(saltelli_runs, tuple(saltelli_runs.data_vars))
        #: Complete rows of Saltelli's design behind the indices.
        self.n_rows = self._y.shape[0] // (space.dimension + 2)
        self._deterministic = deterministic(self._y, self.layout.slices)

    @cached_property
    def _estimates(self) -> tuple[np.ndarray, np.ndarray]:
        first, total = sobol_estimates(self._y, self.space.dimension)
        first[:, self._deterministic] = np.nan
        total[:, self._deterministic] = np.nan
        return first, total

    def _dataset(self, values: np.ndarray) -> xr.Dataset:
        return self.layout.unstack(values, lead=(PARAMETER, np.asarray(self.space.names)), units="1")

    def sobol_first(self) -> xr.Dataset:
        return self._dataset(self._estimates[0])

    def sobol_total(self) -> xr.Dataset:
        return self._dataset(self._estimates[1])

    @cached_property
    def _intervals(self) -> tuple[xr.Dataset, xr.Dataset]:
        if self.n_bootstrap == 0:
            raise self._unsupported("sobol_interval_95")
        columns, last = final_step_layout(self.layout)
        first, total = bootstrap_estimates(self._y[:, columns], self.space.dimension, self.n_bootstrap)
        out = []
        for draws, what in ((first, "first-order"), (total, "total")):
            bounds = percentile_interval(draws)
            bounds[:, :, self._deterministic[columns]] = np.nan
            out.append(interval_dataset(bounds, last, self.space.names, what))
        return out[0], out[1]

    def sobol_interval_95(self) -> tuple[xr.Dataset, xr.Dataset]:
        """Bootstrap 95 % intervals ``(first, total)`` at the last time step, dim ``bound``."""
        return self._intervals

    def summary_extras(self) -> dict[str, Any]:
        """``sobol`` (as a PCE writes it) and ``sobol_interval_95`` of the same shape."""
        first, total = self.sobol_first(), self.sobol_total()
        extras: dict[str, Any] = {
            "sobol": {
                key: {str(name): nested_values(ds[name].transpose(PARAMETER, ...)) for name in ds.data_vars}
                for key, ds in (("first", first), ("total", total))
            }
        }
        if self.n_bootstrap > 0:
            extras["sobol_interval_95"] = intervals_summary(*self.sobol_interval_95())
        return extras


__all__ = ["DEFAULT_BOOTSTRAP", "SobolSamplingMethod", "SobolSamplingResult"]
