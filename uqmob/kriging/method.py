"""The ``kriging`` method: a Gaussian-process surrogate of the runs, and what follows from it.

Settings: ``samples`` (runs, required), ``design`` (``"latin-hypercube"`` default, ``"sobol"``,
``"monte-carlo"``), ``kernel`` (``"matern-5/2"`` default, ``"matern-3/2"``,
``"squared-exponential"``), ``trend`` (``"linear"`` default or ``"constant"``), ``components``
(principal components per time-series output; default enough for 99.99 % of the variance over the
runs, :mod:`uqmob.kriging.basis`), ``restarts`` (extra optimiser starts, default 0 as in scikit-learn:
each costs a whole fit),
``surrogate_samples`` (default 20 000: scrambled Sobol' points at which the surrogate gives the
moments and quantiles), ``sobol_samples`` (default 4096: Saltelli base size on the surrogate for
the Sobol indices), ``quantile_seed``.

Statistics are those of the kriging predictor (the GP mean) under the input distribution; the
GP's own uncertainty is reported apart, as :meth:`KrigingResult.predictive_std` and its average
over the inputs, :meth:`KrigingResult.mean_predictive_std`. Moments, covariances and Sobol indices
are computed on the components and mapped through the output basis (``Var y_c = w_c^T Cov(z) w_c``),
so a long time series costs no more than its few components.
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable, Sequence
from functools import cached_property
from typing import Any

import numpy as np
import xarray as xr
from scipy.stats import qmc

from uqmob.contract import SAMPLE, TIME
from uqmob.designs import make_design
from uqmob.errors import SimulationError, UserInputError
from uqmob.kriging.basis import OutputBasis, output_basis
from uqmob.kriging.gp import ComponentGPs, fit_components
from uqmob.methods import Method
from uqmob.parameters import ParameterSpace
from uqmob.pce.fit import ColumnLayout, constant_columns, spread_about_mean
from uqmob.pce.statistics import deterministic
from uqmob.results import PARAMETER, QUANTILE, Result, _squared, quantile_levels, thinned_steps
from uqmob.sensitivity.final import final_step_layout, nested_values
from uqmob.sensitivity.saltelli import saltelli_indices, saltelli_unit_points

#: Surrogate values computed at once when quantiles need the columns themselves.
_CHUNK_VALUES = 5_000_000


class KrigingMethod(Method):
    """Gaussian-process regression on a space-filling design.

    Examples
    --------
    >>> from uqmob.methods import make_method
    >>> u = {"distribution": "uniform", "lower": 0.0, "upper": 1.0}
    >>> space = ParameterSpace.from_mapping({"a": u, "b": u})
    >>> method = make_method("kriging", space, samples=30, restarts=0)
    >>> design = method.design(seed=0)
    >>> y = (design["a"] + design["b"] ** 2).assign_attrs(units="m")
    >>> result = method.analyze(design, xr.Dataset({"y": y}))
    >>> round(float(result.mean()["y"]), 3), round(float(result.var()["y"]), 3)  # 5/6, 1/12 + 4/45
    (0.833, 0.172)
    """

    @property
    def n_runs(self) -> int:
        return int(self.settings["samples"])

    def design(self, seed: int) -> xr.Dataset:
        return make_design(self.settings["design"], self.space, self.n_runs, seed)

    def analyze(self, design: xr.Dataset, outputs: xr.Dataset) -> KrigingResult:
        design_ok, ok, n_failed = self._successful(design, outputs)
        if ok.sizes[SAMPLE] < 3:
            raise SimulationError(
                f"kriging: only {ok.sizes[SAMPLE]} of {design.sizes[SAMPLE]} runs succeeded; a GP needs 3"
            )
        names: tuple[Hashable, ...] = tuple(ok.data_vars)
        y, layout = ColumnLayout.stack(ok, names)
        xi = self.space.to_standard(design_ok)
        return KrigingResult(self.space, layout, y, xi, design.sizes[SAMPLE], n_failed, self.settings)


class KrigingResult(Result):
    """A kriging surrogate fitted to the successful runs; statistics by sampling it."""

    KINDS = ("kriging",)

    def __init__(
        self,
        space: ParameterSpace,
        layout: ColumnLayout,
        y: np.ndarray,
        xi: np.ndarray,
        n_runs: int,
        n_failed: int,
        settings: dict[str, Any],
    ) -> None:
        super().__init__("kriging", n_runs, n_failed, layout.names, settings)
        self.space = space
        self.layout = layout
        self._y = y
        self._centre = np.array([float(p.standard.mom(1)) for p in space.parameters])
        self._spread = np.array(
            [float(np.sqrt(p.standard.mom(2) - p.standard.mom(1) ** 2)) for p in space.parameters]
        )
        x = self._scaled(xi)
        self._deterministic = deterministic(y, layout.slices)
        self.bases: list[OutputBasis] = []
        self.models: list[ComponentGPs] = []
        s = settings
        for i, sl in enumerate(layout.slices):
            basis = output_basis(y[:, sl], s.get("components"))
            self.bases.append(basis)
            self.models.append(
                fit_components(
                    x, basis.project(y[:, sl]), s.get("kernel", "matern-5/2"), s.get("trend", "linear"),
                    int(s.get("restarts", 0)), seed=i,
                )
            )  # fmt: skip
        self.surrogate_samples = int(s.get("surrogate_samples", 20_000))
        self.sobol_samples = int(s.get("sobol_samples", 4096))
        self.quantile_seed = int(s.get("quantile_seed", 0))

    # -- inputs -----------------------------------------------------------------------------------
    def _scaled(self, xi: np.ndarray) -> np.ndarray:
        """Standard points ``(d, n)`` as GP inputs ``(n, d)``: centred, unit variance."""
        return ((xi - self._centre[:, None]) / self._spread[:, None]).T

    def _unit_points(self, u: np.ndarray) -> np.ndarray:
        return self._scaled(self.space.from_unit_cube(u.T))

    def _components(self, x: np.ndarray) -> list[np.ndarray]:
        return [model.predict(x)[0] for model in self.models]

    @cached_property
    def _samples(self) -> list[np.ndarray]:
        """Components of every output at the ``surrogate_samples`` points."""
        engine = qmc.Sobol(self.space.dimension, scramble=True, rng=np.random.default_rng(self.quantile_seed))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # any sample count, not only 2^m
            u = engine.random(self.surrogate_samples)
        return self._components(self._unit_points(u))

    # -- moments ----------------------------------------------------------------------------------
    def _per_output(self, values: list[np.ndarray], units: str | None = None) -> xr.Dataset:
        return self.layout.unstack(np.concatenate(values), units=units)

    def mean(self) -> xr.Dataset:
        return self._per_output(
            [b.reconstruct(z.mean(axis=0)[None])[0] for b, z in zip(self.bases, self._samples, strict=True)]
        )

    @cached_property
    def _variance(self) -> list[np.ndarray]:
        out = []
        for basis, z in zip(self.bases, self._samples, strict=True):
            cz = np.atleast_2d(np.cov(z, rowvar=False))
            out.append(np.einsum("kc,kl,lc->c", basis.vectors, cz, basis.vectors))
        return out

    def var(self) -> xr.Dataset:
        ds = self._per_output(self._variance)
        for name in ds.data_vars:
            ds[name].attrs["units"] = _squared(str(ds[name].attrs.get("units", "")))
        return ds

    def std(self) -> xr.Dataset:
        return self._per_output([np.sqrt(np.maximum(v, 0.0)) for v in self._variance])

    def cov(self, a: str, b: str) -> xr.DataArray:
        self._check_output(a)
        self._check_output(b)
        ia, ib = self.layout.names.index(a), self.layout.names.index(b)
        ta, tb = self.layout.templates[ia], self.layout.templates[ib]
        if ta.shape != tb.shape:
            raise UserInputError(
                f"cov({a!r}, {b!r}): the outputs have different shapes {ta.shape} and {tb.shape}"
            )
        za, zb = self._samples[ia], self._samples[ib]
        cab = (za - za.mean(axis=0)).T @ (zb - zb.mean(axis=0)) / (za.shape[0] - 1)
        values = np.einsum("kc,kl,lc->c", self.bases[ia].vectors, cab, self.bases[ib].vectors)
        ua, ub = str(ta.attrs.get("units", "")), str(tb.attrs.get("units", ""))
        units = _squared(ua) if ua == ub else f"{ua} {ub}".strip()
        return xr.DataArray(values.reshape(ta.shape), dims=ta.dims, coords=ta.coords, attrs={"units": units})

    # -- quantiles and probabilities (need the columns themselves) ------------------------------
    def _column_values(self, index: int, columns: np.ndarray) -> np.ndarray:
        basis, z = self.bases[index], self._samples[index]
        return basis.mean[columns] + z @ basis.vectors[:, columns]

    def _quantile_columns(self, levels: np.ndarray, selected: np.ndarray) -> np.ndarray:
        out = np.full((len(levels), self.layout.n_columns), np.nan)
        chunk = max(1, _CHUNK_VALUES // self.surrogate_samples)
        for i, sl in enumerate(self.layout.slices):
            local = np.flatnonzero(selected[sl])
            for start in range(0, local.size, chunk):
                cols = local[start : start + chunk]
                out[:, sl.start + cols] = np.quantile(self._column_values(i, cols), levels, axis=0)
        return out

    def quantile(self, q: float | Sequence[float]) -> xr.Dataset:
        """Quantiles of the predictor over ``surrogate_samples`` points, every step."""
        levels = quantile_levels(q)
        values = self._quantile_columns(levels, np.ones(self.layout.n_columns, dtype=bool))
        return self.layout.unstack(values, lead=(QUANTILE, levels))

    def _stored_quantiles(self, q: Sequence[float]) -> xr.Dataset:
        levels = quantile_levels(q)
        selected = np.zeros(self.layout.n_columns, dtype=bool)
        for sl, template in zip(self.layout.slices, self.layout.templates, strict=True):
            block = np.zeros(template.shape, dtype=bool)
            if TIME in template.dims:
                axis = template.dims.index(TIME)
                block[(slice(None),) * axis + (thinned_steps(template.shape[axis], 101),)] = True
            else:
                block[...] = True
            selected[sl] = block.ravel()
        ds = self.layout.unstack(self._quantile_columns(levels, selected), lead=(QUANTILE, levels))
        how = (
            f"{self.surrogate_samples} kriging predictor samples, at most 101 evenly spaced steps of "
            f"'{TIME}', NaN at the others"
        )
        for name in ds.data_vars:
            ds[name].attrs["quantiles_from"] = how
        return ds

    def probability_above(self, name: str, threshold: float) -> xr.DataArray:
        self._check_output(name)
        index = self.layout.names.index(name)
        template = self.layout.templates[index]
        sl = self.layout.slices[index]
        values = self._column_values(index, np.arange(sl.stop - sl.start))
        p = (values > threshold).mean(axis=0)
        return xr.DataArray(
            p.reshape(template.shape), dims=template.dims, coords=template.coords, attrs={"units": "1"}
        )

    def final_samples(self, n_samples: int | None = None, seed: int | None = None) -> xr.Dataset:
        """The predictor at ``surrogate_samples`` points, at the last time step (arguments ignored)."""
        columns, last = final_step_layout(self.layout)
        values = []
        for i, sl in enumerate(self.layout.slices):
            local = columns[(columns >= sl.start) & (columns < sl.stop)] - sl.start
            values.append(self._column_values(i, local))
        flat = np.concatenate(values, axis=1)
        return last.unstack(flat, lead=(SAMPLE, np.arange(flat.shape[0])))

    # -- the surrogate itself ---------------------------------------------------------------------
    def _points(self, points: xr.Dataset) -> np.ndarray:
        missing = [name for name in self.space.names if name not in points]
        if missing:
            raise UserInputError(f"surrogate points lack parameters {missing}; need {list(self.space.names)}")
        self.space.check_support(points, "surrogate points")
        return self._scaled(self.space.to_standard(points))

    def surrogate(self, points: xr.Dataset) -> xr.Dataset:
        x = self._points(points)
        values = np.concatenate(
            [b.reconstruct(z) for b, z in zip(self.bases, self._components(x), strict=True)], axis=1
        )
        coord = points[SAMPLE].values if SAMPLE in points.coords else np.arange(x.shape[0])
        return self.layout.unstack(values, lead=(SAMPLE, coord))

    def _predictive_variance(self, x: np.ndarray) -> list[np.ndarray]:
        """``(m, C)`` per output: ``sum_k W_kc^2 sigma_k(x)^2`` (the components' GPs are independent)."""
        out = []
        for basis, model in zip(self.bases, self.models, strict=True):
            _, sd = model.predict(x, return_std=True)
            assert sd is not None
            out.append((sd**2) @ basis.vectors**2)
        return out

    def predictive_std(self, points: xr.Dataset) -> xr.Dataset:
        """The GP's predictive standard deviation at new points (dim ``sample``)."""
        x = self._points(points)
        values = np.sqrt(np.concatenate(self._predictive_variance(x), axis=1))
        coord = points[SAMPLE].values if SAMPLE in points.coords else np.arange(x.shape[0])
        return self.layout.unstack(values, lead=(SAMPLE, coord))

    @cached_property
    def _mean_predictive_std(self) -> np.ndarray:
        n = min(self.surrogate_samples, 4096)
        engine = qmc.Sobol(
            self.space.dimension, scramble=True, rng=np.random.default_rng(self.quantile_seed + 1)
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            u = engine.random(n)
        variance = self._predictive_variance(self._unit_points(u))
        return np.sqrt(np.concatenate([v.mean(axis=0) for v in variance]))

    def mean_predictive_std(self) -> xr.Dataset:
        """``sqrt(E_x[sigma^2(x)])``: the GP's predictive std averaged over the input distribution."""
        return self.layout.unstack(self._mean_predictive_std)

    # -- quality and sensitivity ------------------------------------------------------------------
    def loo_error(self) -> xr.Dataset:
        """Relative leave-one-out error per column (GP hyperparameters and output basis kept)."""
        values = []
        for sl, basis, model in zip(self.layout.slices, self.bases, self.models, strict=True):
            y = self._y[:, sl]
            truncation = y - basis.reconstruct(basis.project(y))
            residual = truncation + model.loo_residuals @ basis.vectors
            with np.errstate(divide="ignore", invalid="ignore"):
                loo = (residual**2).sum(axis=0) / spread_about_mean(y)
            values.append(np.where(constant_columns(y), np.nan, loo))
        flat = np.concatenate(values)
        flat[self._deterministic] = np.nan
        return self.layout.unstack(flat, units="1")

    def deterministic(self) -> xr.Dataset:
        return self.layout.unstack(self._deterministic, units="")

    @cached_property
    def _sobol(self) -> tuple[np.ndarray, np.ndarray]:
        """Saltelli 2010 (first) and Jansen (total) estimators on the predictor, per column.

        The estimators (:func:`~uqmob.sensitivity.saltelli.saltelli_indices`) run on the
        components and map through each output's basis, so a long time series costs no more
        than its few components.
        """
        d, n = self.space.dimension, self.sobol_samples
        u = saltelli_unit_points(d, n, np.random.default_rng(self.quantile_seed + 2))
        z_all = self._components(self._unit_points(u))
        first, total = [], []
        for basis, z in zip(self.bases, z_all, strict=True):
            zs = z.reshape(d + 2, n, -1)
            f, t = saltelli_indices(zs[0], zs[1], zs[2:], vectors=basis.vectors)
            first.append(f)
            total.append(t)
        first_all, total_all = np.concatenate(first, axis=1), np.concatenate(total, axis=1)
        first_all[:, self._deterministic] = np.nan
        total_all[:, self._deterministic] = np.nan
        return first_all, total_all

    def _indices(self, values: np.ndarray) -> xr.Dataset:
        return self.layout.unstack(values, lead=(PARAMETER, np.asarray(self.space.names)), units="1")

    def sobol_first(self) -> xr.Dataset:
        return self._indices(self._sobol[0])

    def sobol_total(self) -> xr.Dataset:
        return self._indices(self._sobol[1])

    def summary_extras(self) -> dict[str, Any]:
        """The ``kriging`` entry: kernel, trend, components per output, mean predictive std."""
        spread = self.mean_predictive_std()
        return {
            "kriging": {
                "kernel": self.settings.get("kernel"),
                "trend": self.settings.get("trend"),
                "components": {
                    str(n): b.n_components for n, b in zip(self.layout.names, self.bases, strict=True)
                },
                "kept_variance": {
                    str(n): float(b.kept_variance) for n, b in zip(self.layout.names, self.bases, strict=True)
                },
                "mean_predictive_std": {str(n): nested_values(spread[n]) for n in spread.data_vars},
            }
        }


__all__ = ["KrigingMethod", "KrigingResult"]
