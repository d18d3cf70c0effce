"""A PCE result that also answers interaction, closed and interval Sobol queries.

:class:`PCESensitivityResult` is what :class:`uqmob.methods.PCEMethod` returns; on top of
:class:`uqmob.results.PCEResult` it has

``sobol_second()``
    ``S_ij`` (first-order ``S_i`` on the diagonal), dims ``(parameter, parameter_2, ...)``;
``sobol_closed(names)``
    the closed index of any subset of inputs (the share of ``Var E[y | x_u]``);
``sobol_interval_95()``
    bootstrap 95 % intervals of the first and total indices at the last time step (dim ``bound``
    = ``low, high``), refitting on each of ``sobol_bootstrap`` resamples of the runs;
``condition_number()``
    of the regression matrix of the successful runs;
``summary_extras()``
    ``condition_number``, ``sobol_interval_95`` and ``sobol_second`` for ``summary.json``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np
import xarray as xr

from uqmob.errors import UserInputError, unknown_name_message
from uqmob.pce.interactions import second_order_indices, subset_index
from uqmob.results import PARAMETER, PCEResult
from uqmob.sensitivity.bootstrap import DEFAULT_PCE_BOOTSTRAP, pce_bootstrap_indices
from uqmob.sensitivity.final import (
    BOUND,
    final_step_layout,
    nested_bounds,
    nested_values,
    percentile_interval,
)
from uqmob.store import finite_or_none

#: The second parameter dim of a matrix of indices.
PARAMETER_2 = "parameter_2"


def interval_dataset(low_high: np.ndarray, layout: Any, names: Sequence[str], what: str) -> xr.Dataset:
    """``(2, dimension, n_columns)`` bounds as a Dataset with dims ``(bound, parameter, ...)``."""
    parts = [layout.unstack(low_high[k], lead=(PARAMETER, np.asarray(names)), units="1") for k in range(2)]
    ds = xr.concat(parts, dim=xr.DataArray(["lower", "upper"], dims=BOUND, name=BOUND))
    for name in ds.data_vars:
        ds[name].attrs.update(units="1", long_name=f"95 % interval of the {what} Sobol index of {name}")
    return ds


def intervals_summary(first: xr.Dataset, total: xr.Dataset) -> dict[str, Any]:
    """``{"first": {OUTPUT: {PARAMETER: [low, high]}}, "total": ...}`` at the last time step."""
    return {
        key: {str(name): nested_bounds(ds[name].transpose(PARAMETER, ..., BOUND)) for name in ds.data_vars}
        for key, ds in (("first", first), ("total", total))
    }


class PCESensitivityResult(PCEResult):
    """A :class:`~uqmob.results.PCEResult` with interaction and interval indices.

    ``psi`` and ``y`` (the design matrix of the successful runs on :attr:`basis` and their
    outputs, flattened as :attr:`layout`) are kept for the bootstrap; without them
    :meth:`sobol_interval_95` is unsupported.

    Examples
    --------
    >>> from uqmob.methods import make_method
    >>> from uqmob.parameters import ParameterSpace
    >>> u = {"distribution": "uniform", "lower": -1.0, "upper": 1.0}
    >>> space = ParameterSpace.from_mapping({"a": u, "b": u})
    >>> method = make_method("pce", space, order=2, design="sobol", samples=32)
    >>> design = method.design(seed=0)
    >>> y = (design["a"] + design["a"] * design["b"]).assign_attrs(units="1")
    >>> result = method.analyze(design, xr.Dataset({"y": y}))
    >>> s2 = result.sobol_second()["y"]
    >>> round(float(s2.sel(parameter="a", parameter_2="b")), 4)  # Var(ab) / Var(a + ab) = (1/9) / (4/9)
    0.25
    >>> round(float(result.sobol_closed(["a"])["y"]), 4)
    0.75
    """

    def __init__(self, *args: Any, psi: np.ndarray | None = None, y: np.ndarray | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self._psi = psi
        self._y = y
        self.n_bootstrap = int(self.settings.get("sobol_bootstrap", DEFAULT_PCE_BOOTSTRAP))

    def __repr__(self) -> str:
        # to a user this is the PCE result (the class only adds queries): print it as one
        return super().__repr__().replace(type(self).__name__, "PCEResult", 1)

    def _indices(self, names: Sequence[str]) -> list[int]:
        problems = [
            unknown_name_message("parameter", n, self.space.names) for n in names if n not in self.space.names
        ]
        if problems or not names:
            raise UserInputError("; ".join(problems) or "sobol_closed: give at least one parameter")
        return [self.space.names.index(n) for n in names]

    def sobol_second(self) -> xr.Dataset:
        """Second-order indices ``S_ij`` (``S_i`` on the diagonal) over ``(parameter, parameter_2)``."""
        d = self.space.dimension
        matrix = second_order_indices(self.basis.multi_indices, self._c, self._deterministic)
        ds = self.layout.unstack(matrix.reshape(d * d, -1), lead=("pair", None), units="1")
        names = np.asarray(self.space.names)
        out = {}
        for name, da in ds.data_vars.items():
            values = da.values.reshape((d, d, *da.shape[1:]))
            out[name] = xr.DataArray(
                values,
                dims=(PARAMETER, PARAMETER_2, *da.dims[1:]),
                coords={
                    **{k: v for k, v in da.coords.items() if k != "pair"},
                    PARAMETER: names,
                    PARAMETER_2: names,
                },
                attrs={
                    **da.attrs,
                    "long_name": f"second-order Sobol indices of {name} (first-order on the diagonal)",
                },
            )
        return xr.Dataset(out)

    def sobol_closed(self, names: Sequence[str]) -> xr.Dataset:
        """Closed Sobol index of the inputs ``names``: ``Var E[y | x_names] / Var y``."""
        index = subset_index(
            self.basis.multi_indices, self._c, self._indices(list(names)), self._deterministic, closed=True
        )
        return self.layout.unstack(index, units="1")

    def sobol_subset(self, names: Sequence[str]) -> xr.Dataset:
        """Sobol index of the interaction of exactly the inputs ``names`` (no main effects)."""
        index = subset_index(
            self.basis.multi_indices, self._c, self._indices(list(names)), self._deterministic
        )
        return self.layout.unstack(index, units="1")

    def condition_number(self) -> float:
        """2-norm condition number of the regression matrix of the successful runs on the kept
        terms (1 for an orthogonal design; large: the runs determine some terms poorly)."""
        if self._psi is None:
            raise self._unsupported("condition_number")
        return float(np.linalg.cond(self._psi))

    @cached_property
    def _intervals(self) -> tuple[xr.Dataset, xr.Dataset]:
        if self._psi is None or self._y is None or self.n_bootstrap == 0:
            raise self._unsupported("sobol_interval_95")
        columns, last = final_step_layout(self.layout)
        masks = np.concatenate([self.basis.first_order_mask(), self.basis.total_order_mask()])
        constant = int(np.flatnonzero(self.basis.multi_indices.sum(axis=1) == 0)[0])
        draws = pce_bootstrap_indices(
            self._psi,
            self._y[:, columns],
            self._kept[:, columns],
            masks,
            self.n_bootstrap,
            self.quantile_seed,
            constant,
        )
        bounds = percentile_interval(draws)  # (2, 2d, columns)
        bounds[:, :, self._deterministic[columns]] = np.nan
        d = self.space.dimension
        first = interval_dataset(bounds[:, :d], last, self.space.names, "first-order")
        total = interval_dataset(bounds[:, d:], last, self.space.names, "total")
        return first, total

    def sobol_interval_95(self) -> tuple[xr.Dataset, xr.Dataset]:
        """Bootstrap 95 % intervals ``(first, total)`` at the last time step, dim ``bound``."""
        return self._intervals

    def summary_extras(self) -> dict[str, Any]:
        """``sobol_interval_95`` (when bootstrapped) and ``sobol_second`` at the last time step."""
        extras: dict[str, Any] = {}
        if self._psi is not None:
            extras["condition_number"] = finite_or_none(self.condition_number())
        if self._psi is not None and self.n_bootstrap > 0:
            extras["sobol_interval_95"] = intervals_summary(*self.sobol_interval_95())
        second = self.sobol_second()
        extras["sobol_second"] = {
            str(name): nested_values(second[name].transpose(PARAMETER, PARAMETER_2, ...))
            for name in second.data_vars
        }
        return extras


__all__ = ["PARAMETER_2", "PCESensitivityResult", "interval_dataset", "intervals_summary"]
