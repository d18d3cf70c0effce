"""One results API for every UQ method: the same queries on Monte Carlo, LHS and PCE results.

Every query returns xarray objects with ``sample`` reduced away and units kept:

=================== =========================== =================================================
query               Monte Carlo / LHS            PCE
=================== =========================== =================================================
``mean``            sample mean (eq. 9)          ``c_0``
``std``, ``var``    ``n - 1`` estimator          ``sum_{j>0} c_j^2``
``cov(a, b)``       ``n - 1`` estimator (eq. 10) ``sum_{j>0} c_j^a c_j^b``
``quantile(q)``     of the runs                  of surrogate samples (``quantile_samples``)
``probability_above`` fraction of the runs       fraction of surrogate samples
``ellipses``        eqs. (9)-(15) from the moments above
``standard_error``  ``s / sqrt(n)``              unsupported
``mean_interval``   ``mean ± t s / sqrt(n)``     unsupported
``std_standard_error`` fourth-moment formula     unsupported
``std_interval``    ``s ± 1.96 se(s)``           unsupported
``quantile_interval`` bootstrap (1000, seeded)   unsupported
``ellipse_intervals`` bootstrap (1000, seeded)   unsupported
``final_samples``   the runs at the last step    surrogate samples at the last step
``final_quantiles`` of ``final_samples`` (5, 25, 50, 75, 95 % by default)
``sobol_first``,    unsupported                  from the coefficients (NaN if deterministic)
``sobol_total``
``loo_error``       unsupported                  analytic leave-one-out (hat matrix); corrected
                                                 for sparse fits
``kept_terms``      unsupported                  which terms each output kept (dim ``term``)
``degree``          unsupported                  the (chosen) total degree per output
``surrogate``       unsupported                  the polynomial at new points
``coefficients``    unsupported                  Dataset with a ``term`` dim
=================== =========================== =================================================

A query a method cannot answer raises :class:`UnsupportedQuery`. The intervals (dim ``bound``
with ``lower`` and ``upper``) are 95 % by default and measure the sampling error of a Monte Carlo
or LHS statistic (for LHS the i.i.d. formulas are conservative: stratification only lowers the
variance of a mean). A PCE's moments have no sampling error, only the surrogate's (its LOO error).
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Hashable, Sequence
from functools import cached_property

import numpy as np
import xarray as xr

from uqmob import sample_statistics as ss
from uqmob.contract import SAMPLE, TERM, TIME
from uqmob.ellipses import confidence_ellipses, ellipse_intervals
from uqmob.errors import UqmobError, UserInputError, unknown_name_message
from uqmob.parameters import ParameterSpace
from uqmob.pce import statistics as pstats
from uqmob.pce import surrogate as psur
from uqmob.pce.basis import Basis
from uqmob.pce.fit import ColumnLayout, coefficient_dataset

PARAMETER = "parameter"
QUANTILE = "quantile"


#: The quantile levels the report and ``summary.json`` give of every output at the last time step.
FINAL_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


class UnsupportedQuery(UqmobError):
    """A result was asked for something its method cannot answer (e.g. Sobol indices of Monte Carlo)."""


def _squared(units: str) -> str:
    return units if units in ("", "1") else f"({units})^2"


def quantile_levels(q: float | Sequence[float]) -> np.ndarray:
    """``q`` as a 1-D array of levels in [0, 1]; a :class:`UserInputError` otherwise.

    Examples
    --------
    >>> quantile_levels(0.5).tolist()
    [0.5]
    >>> quantile_levels([0.05, 1.5])
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: quantile level 1.5: must be a number in [0, 1]
    """
    try:
        levels = np.atleast_1d(np.asarray(q, dtype=float))
    except (TypeError, ValueError):
        raise UserInputError(f"quantile levels {q!r}: must be numbers in [0, 1]") from None
    if levels.ndim != 1 or levels.size == 0:
        raise UserInputError(f"quantile levels {q!r}: must be one number or a list of numbers in [0, 1]")
    bad = levels[~((levels >= 0) & (levels <= 1))]
    if bad.size:
        raise UserInputError(f"quantile level {float(bad[0])!r}: must be a number in [0, 1]")
    return levels


class Result(ABC):
    """Statistics of one UQ method's runs. Subclasses answer what their method can.

    Attributes
    ----------
    kind
        The method: ``"monte-carlo"``, ``"latin-hypercube"`` or ``"pce"``.
    n_runs
        Runs in the design (successful and failed).
    n_failed
        Runs left out because their ``status`` was not ok or an output was not finite.
    output_names
        The numeric outputs the statistics cover.
    settings
        The method's settings.
    """

    kind: str

    def __init__(
        self, kind: str, n_runs: int, n_failed: int, output_names: Sequence[Hashable], settings: dict
    ):
        self.kind = kind
        self.n_runs = int(n_runs)
        self.n_failed = int(n_failed)
        self.output_names = tuple(output_names)
        self.settings = dict(settings)

    def __repr__(self) -> str:
        return (
            f"<{type(self).__name__} {self.kind}: {self.n_runs} runs, {self.n_failed} failed, "
            f"outputs {', '.join(map(str, self.output_names))}>"
        )

    #: The method kinds whose results are instances of this class.
    KINDS: tuple[str, ...] = ()

    def _unsupported(self, query: str) -> UnsupportedQuery:
        """The error for a query this result's method cannot answer, naming the methods that can."""
        base = getattr(Result, query, None)
        able = dict.fromkeys(
            kind
            for cls in _result_classes()
            if getattr(cls, query, None) is not None and getattr(cls, query, None) is not base
            for kind in cls.KINDS
        )
        who = " and ".join(able) if able else "no method"
        return UnsupportedQuery(f"the {self.kind} method cannot answer {query}(); {who} can")

    def _check_output(self, name: str) -> None:
        if name not in self.output_names:
            raise UserInputError(unknown_name_message("output", name, map(str, self.output_names)))

    # -- queries every method answers -----------------------------------------------------------
    @abstractmethod
    def mean(self) -> xr.Dataset:
        """Mean of every output (``sample`` reduced away)."""

    @abstractmethod
    def var(self) -> xr.Dataset:
        """Variance of every output."""

    @abstractmethod
    def std(self) -> xr.Dataset:
        """Standard deviation of every output."""

    @abstractmethod
    def cov(self, a: str, b: str) -> xr.DataArray:
        """Covariance of outputs ``a`` and ``b`` at each remaining coordinate (``n - 1`` for samples)."""

    @abstractmethod
    def quantile(self, q: float | Sequence[float]) -> xr.Dataset:
        """Quantiles of every output, with a ``quantile`` dim."""

    @abstractmethod
    def probability_above(self, name: str, threshold: float) -> xr.DataArray:
        """Probability that output ``name`` exceeds ``threshold``, per remaining dim."""

    def ellipses(
        self, x: str = "x", y: str = "y", probabilities: float | Sequence[float] = (0.68, 0.95)
    ) -> xr.Dataset:
        """Confidence ellipses of ``(x, y)`` for each probability and time step (eqs. 9-15).

        See :func:`uqmob.ellipses.confidence_ellipses` for the variables.
        """
        self._check_output(x)
        self._check_output(y)
        mean, var = self.mean(), self.var()
        return confidence_ellipses(mean[x], mean[y], var[x], var[y], self.cov(x, y), probabilities)

    def _stored_quantiles(self, q: Sequence[float]) -> xr.Dataset:
        """The quantiles :meth:`to_dataset` stores (by default those of :meth:`quantile`)."""
        ds = self.quantile(q)
        for name in ds.data_vars:
            ds[name].attrs["quantiles_from"] = "the successful runs, every step"
        return ds

    # -- queries only some methods answer ---------------------------------------------------------
    def standard_error(self) -> xr.Dataset:
        """Standard error of the mean (sampling methods)."""
        raise self._unsupported("standard_error")

    def mean_interval(self, level: float = ss.LEVEL) -> xr.Dataset:
        """Confidence interval of the mean (sampling methods), dim ``bound``."""
        raise self._unsupported("mean_interval")

    def std_standard_error(self) -> xr.Dataset:
        """Standard error of the standard deviation (sampling methods)."""
        raise self._unsupported("std_standard_error")

    def std_interval(self, level: float = ss.LEVEL) -> xr.Dataset:
        """Confidence interval of the standard deviation (sampling methods), dim ``bound``."""
        raise self._unsupported("std_interval")

    def quantile_interval(self, q: float | Sequence[float], level: float = ss.LEVEL) -> xr.Dataset:
        """Bootstrap interval of each quantile (sampling methods), dims ``bound, quantile``."""
        raise self._unsupported("quantile_interval")

    def ellipse_intervals(
        self,
        x: str = "x",
        y: str = "y",
        probabilities: float | Sequence[float] = (0.68, 0.95),
        level: float = ss.LEVEL,
    ) -> xr.Dataset:
        """Bootstrap intervals of the ellipses' centre, axes and angle (sampling methods), dim ``bound``."""
        raise self._unsupported("ellipse_intervals")

    def final_samples(self, n_samples: int | None = None, seed: int | None = None) -> xr.Dataset:
        """Samples of every output at the last time step (dim ``sample``): the runs, or surrogate draws."""
        raise self._unsupported("final_samples")

    def final_quantiles(self, q: float | Sequence[float] = FINAL_QUANTILES) -> xr.Dataset:
        """Quantiles at the last time step, of :meth:`final_samples` (dim ``quantile``).

        Examples
        --------
        >>> ds = xr.Dataset({"y": (("sample", "time"), np.arange(10.0).reshape(5, 2))})
        >>> SampleResult("monte-carlo", ds, 5, 0, {}).final_quantiles([0.5])["y"].values.tolist()
        [5.0]
        """
        return ss.sample_quantile(self.final_samples(), quantile_levels(q).tolist())

    def sobol_first(self) -> xr.Dataset:
        """First-order Sobol indices, with a ``parameter`` dim."""
        raise self._unsupported("sobol_first")

    def sobol_total(self) -> xr.Dataset:
        """Total Sobol indices, with a ``parameter`` dim."""
        raise self._unsupported("sobol_total")

    def loo_error(self) -> xr.Dataset:
        """Relative leave-one-out error of the surrogate."""
        raise self._unsupported("loo_error")

    def deterministic(self) -> xr.Dataset:
        """True where an output does not vary with the inputs."""
        raise self._unsupported("deterministic")

    def kept_terms(self) -> xr.Dataset:
        """Which expansion terms each output kept (booleans with a ``term`` dim)."""
        raise self._unsupported("kept_terms")

    def degree(self) -> xr.Dataset:
        """The total degree of the candidate basis each output was fitted with."""
        raise self._unsupported("degree")

    def surrogate(self, points: xr.Dataset) -> xr.Dataset:
        """The surrogate evaluated at new points (physical units, dim ``sample``)."""
        raise self._unsupported("surrogate")

    @property
    def coefficients(self) -> xr.Dataset:
        """Expansion coefficients with a ``term`` dim."""
        raise self._unsupported("coefficients")

    # -- storage ----------------------------------------------------------------------------------
    def to_dataset(
        self, quantiles: Sequence[float] = (0.05, 0.5, 0.95), ellipse_xy: tuple[str, str] | None = ("x", "y")
    ) -> xr.Dataset:
        """Every statistic in one netCDF-safe Dataset: ``<output>__mean``, ``<output>__std``, ...

        Parameters
        ----------
        quantiles
            Quantile levels to store (``<output>__quantile``, dim ``quantile``); empty for none.
        ellipse_xy
            Outputs whose 68 % and 95 % ellipses are stored as ``ellipse__<variable>`` when both
            exist.

        Booleans (``__deterministic``, ``__kept_terms``) are stored as int8; the ``term`` dim has
        a string coordinate ``term_label``. Sampling methods store the quantiles of their runs at
        every step; a PCE stores cheaper ones than :meth:`PCEResult.quantile` (see
        :meth:`PCEResult._stored_quantiles`), and says how in the variables' attrs.
        """
        parts: dict[str, xr.Dataset] = {"mean": self.mean(), "std": self.std()}
        if len(quantiles):
            parts["quantile"] = self._stored_quantiles(quantiles)
        queries = (
            "standard_error",
            "std_standard_error",
            "sobol_first",
            "sobol_total",
            "loo_error",
            "deterministic",
        )
        for query in (*queries, "kept_terms", "degree"):
            try:
                parts[query] = getattr(self, query)()
            except UnsupportedQuery:
                continue
        try:
            parts["coefficients"] = self.coefficients
        except UnsupportedQuery:
            pass
        variables: dict[str, xr.DataArray] = {}
        for statistic, ds in parts.items():
            for name, da in ds.data_vars.items():
                stored = da.astype("int8").assign_attrs(da.attrs) if da.dtype == bool else da
                variables[f"{name!s}__{statistic}"] = stored
        if ellipse_xy is not None and all(v in self.output_names for v in ellipse_xy):
            for name, da in self.ellipses(*ellipse_xy).data_vars.items():
                variables[f"ellipse__{name!s}"] = da
        out = xr.Dataset(variables)
        for coord in (PARAMETER, "term_label"):
            if coord in out.coords:
                out = out.assign_coords({coord: out[coord].astype(str)})
        if "quantile" in parts and parts["quantile"].data_vars:
            first = next(iter(parts["quantile"].data_vars.values()))
            out.attrs["quantiles_from"] = first.attrs["quantiles_from"]
        out.attrs.update(
            {
                "method": self.kind,
                "n_runs": self.n_runs,
                "n_failed": self.n_failed,
                "settings": json.dumps(self.settings, sort_keys=True, default=str),
            }
        )
        return out


def _result_classes() -> list[type[Result]]:
    """Every method's result class, whatever has been imported so far (so that a message naming
    the methods that answer a query is the same in every process)."""
    import importlib

    for module in ("uqmob.sensitivity.method", "uqmob.sensitivity.pce_result", "uqmob.kriging.method"):
        importlib.import_module(module)
    found: list[type[Result]] = []
    todo = list(Result.__subclasses__())
    while todo:
        cls = todo.pop(0)
        found.append(cls)
        todo.extend(cls.__subclasses__())
    return found


class SampleResult(Result):
    """Statistics of Monte Carlo or Latin hypercube runs (only the successful ones are kept).

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("sample", [1.0, 2.0, 3.0], {"units": "m"}), "y": ("sample", [2.0, 4.0, 6.5])})
    >>> r = SampleResult("monte-carlo", ds, n_runs=4, n_failed=1, settings={"samples": 4})
    >>> float(r.mean()["x"]), float(r.cov("x", "y"))
    (2.0, 2.25)
    >>> r.sobol_first()  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob.results.UnsupportedQuery: the monte-carlo method cannot answer sobol_first(); pce and ... can
    """

    KINDS = ("monte-carlo", "latin-hypercube")

    def __init__(self, kind: str, samples: xr.Dataset, n_runs: int, n_failed: int, settings: dict) -> None:
        super().__init__(kind, n_runs, n_failed, list(samples.data_vars), settings)
        self.samples = samples

    @property
    def n_ok(self) -> int:
        return int(self.samples.sizes[SAMPLE])

    def mean(self) -> xr.Dataset:
        return ss.sample_mean(self.samples)

    def var(self) -> xr.Dataset:
        return ss.sample_var(self.samples)

    def std(self) -> xr.Dataset:
        return ss.sample_std(self.samples)

    def cov(self, a: str, b: str) -> xr.DataArray:
        self._check_output(a)
        self._check_output(b)
        return ss.sample_cov(self.samples[a], self.samples[b])

    def standard_error(self) -> xr.Dataset:
        return ss.standard_error(self.samples)

    def mean_interval(self, level: float = ss.LEVEL) -> xr.Dataset:
        return ss.mean_interval(self.samples, level)

    def std_standard_error(self) -> xr.Dataset:
        return ss.std_standard_error(self.samples)

    def std_interval(self, level: float = ss.LEVEL) -> xr.Dataset:
        return ss.std_interval(self.samples, level)

    def quantile_interval(self, q: float | Sequence[float], level: float = ss.LEVEL) -> xr.Dataset:
        return ss.quantile_interval(self.samples, quantile_levels(q).tolist(), level)

    def ellipse_intervals(
        self,
        x: str = "x",
        y: str = "y",
        probabilities: float | Sequence[float] = (0.68, 0.95),
        level: float = ss.LEVEL,
    ) -> xr.Dataset:
        """Percentile-bootstrap intervals of the ellipses (:func:`uqmob.ellipses.ellipse_intervals`).

        Examples
        --------
        >>> rng = np.random.default_rng(2)
        >>> ds = xr.Dataset({"x": ("sample", rng.normal(0, 2, 400)), "y": ("sample", rng.normal(0, 1, 400))})
        >>> r = SampleResult("monte-carlo", ds, n_runs=400, n_failed=0, settings={})
        >>> iv = r.ellipse_intervals(probabilities=[0.95]).semi_major.values.ravel()
        >>> bool(iv[0] < 2 * 2.4477 < iv[1])  # the true semi-major axis, C sigma_x
        True
        """
        self._check_output(x)
        self._check_output(y)
        samples = self.samples[[x, y]]
        if SAMPLE in samples.coords:  # a resample picks positions: the same runs in any order, same result
            samples = samples.sortby(SAMPLE)
        moments = ss.bootstrap_moments(samples[x], samples[y])
        replicates = confidence_ellipses(
            moments["mean_a"],
            moments["mean_b"],
            moments["var_a"],
            moments["var_b"],
            moments["cov_ab"],
            probabilities,
        )
        return ellipse_intervals(self.ellipses(x, y, probabilities), replicates, level)

    def final_samples(self, n_samples: int | None = None, seed: int | None = None) -> xr.Dataset:
        """The successful runs at the last time step (``n_samples`` and ``seed`` are ignored)."""
        return self.samples.isel({TIME: -1}) if TIME in self.samples.dims else self.samples

    def quantile(self, q: float | Sequence[float]) -> xr.Dataset:
        return ss.sample_quantile(self.samples, quantile_levels(q).tolist())

    def probability_above(self, name: str, threshold: float) -> xr.DataArray:
        self._check_output(name)
        return (self.samples[name] > threshold).mean(SAMPLE).assign_attrs(units="1")


#: Surrogate samples behind the quantiles :meth:`Result.to_dataset` stores for a PCE (setting
#: ``stored_quantile_samples``): the 5 % quantile of a normal output to about 0.02 std.
STORED_QUANTILE_SAMPLES = 10_000
#: Time steps at which a PCE's stored quantiles are computed (setting ``stored_quantile_steps``).
STORED_QUANTILE_STEPS = 101


def thinned_steps(n_steps: int, max_steps: int | None) -> np.ndarray:
    """At most ``max_steps`` evenly spaced step indices of ``0..n_steps-1``, first and last included.

    Examples
    --------
    >>> thinned_steps(11, 3).tolist(), thinned_steps(4, 10).tolist(), thinned_steps(3, None).tolist()
    ([0, 5, 10], [0, 1, 2, 3], [0, 1, 2])
    """
    if max_steps is None or n_steps <= max_steps:
        return np.arange(n_steps)
    return np.unique(np.round(np.linspace(0, n_steps - 1, max_steps)).astype(int))


class PCEResult(Result):
    """A polynomial chaos expansion fitted to the successful runs, and what follows from it.

    Built by :class:`uqmob.methods.PCEMethod`; statistics come from the coefficients. ``basis``
    holds the terms that at least one output kept (all candidates for least squares);
    ``kept`` says, per column, which of them it uses (default: all), ``degree`` the candidate
    degree per output variable (default: the ``order`` setting) and ``n_candidates`` how many
    candidate terms the fit chose from (default: the basis size).
    """

    KINDS = ("pce",)

    def __init__(
        self,
        space: ParameterSpace,
        basis: Basis,
        layout: ColumnLayout,
        coefficients: np.ndarray,
        loo: np.ndarray,
        is_deterministic: np.ndarray,
        n_runs: int,
        n_failed: int,
        settings: dict,
        kept: np.ndarray | None = None,
        degree: np.ndarray | None = None,
        n_candidates: int | None = None,
    ) -> None:
        super().__init__("pce", n_runs, n_failed, layout.names, settings)
        self.space = space
        self.basis = basis
        self.layout = layout
        self._c = coefficients
        self._loo = loo
        self._deterministic = is_deterministic
        self._kept = np.ones(coefficients.shape, dtype=bool) if kept is None else np.asarray(kept, dtype=bool)
        order = int(settings.get("order", basis.order))
        self._degree = np.full(len(layout.names), order) if degree is None else np.asarray(degree, dtype=int)
        self.n_candidates = basis.n_terms if n_candidates is None else int(n_candidates)
        self.quantile_samples = int(settings.get("quantile_samples", 100_000))
        self.quantile_seed = int(settings.get("quantile_seed", 0))
        self.stored_quantile_samples = int(settings.get("stored_quantile_samples", STORED_QUANTILE_SAMPLES))
        steps = settings.get("stored_quantile_steps", STORED_QUANTILE_STEPS)
        self.stored_quantile_steps = int(steps) if steps else None  # 0 or None: every step (TOML has no None)

    @cached_property
    def _variance(self) -> np.ndarray:
        return pstats.variance(self._c)

    def _squared_units(self, ds: xr.Dataset) -> xr.Dataset:
        for name in ds.data_vars:
            ds[name].attrs["units"] = _squared(str(ds[name].attrs.get("units", "")))
        return ds

    def mean(self) -> xr.Dataset:
        return self.layout.unstack(pstats.mean(self._c))

    def var(self) -> xr.Dataset:
        return self._squared_units(self.layout.unstack(self._variance))

    def std(self) -> xr.Dataset:
        return self.layout.unstack(np.sqrt(self._variance))

    @cached_property
    def coefficients(self) -> xr.Dataset:  # type: ignore[override]
        return coefficient_dataset(self._c, self.layout, self.basis.term_labels())

    def cov(self, a: str, b: str) -> xr.DataArray:
        self._check_output(a)
        self._check_output(b)
        ca, cb = self.coefficients[a], self.coefficients[b]
        ua, ub = ca.attrs.get("units", ""), cb.attrs.get("units", "")
        units = _squared(ua) if ua == ub else f"{ua} {ub}".strip()
        return pstats.covariance(ca, cb).assign_attrs(units=units)

    def _sobol(self, mask: np.ndarray) -> xr.Dataset:
        shares = pstats.sobol_indices(self._c, mask, self._deterministic)
        ds = self.layout.unstack(shares, lead=(PARAMETER, np.asarray(self.space.names)), units="1")
        return ds

    def sobol_first(self) -> xr.Dataset:
        return self._sobol(self.basis.first_order_mask())

    def sobol_total(self) -> xr.Dataset:
        return self._sobol(self.basis.total_order_mask())

    def loo_error(self) -> xr.Dataset:
        return self.layout.unstack(self._loo, units="1")

    def deterministic(self) -> xr.Dataset:
        return self.layout.unstack(self._deterministic, units="")

    def kept_terms(self) -> xr.Dataset:
        """Which terms each output kept: bool over ``term`` (labels in ``term_label``).

        An output fitted on one basis for all its columns (a time series under a sparse fit, or
        least squares) has dims ``(term,)``; otherwise ``(term, *its dims)``. The Dataset's
        ``n_candidates`` attribute is the size of the candidate set the terms were chosen from.
        """
        labels = np.asarray(self.basis.term_labels(), dtype=str)
        terms = np.arange(self.basis.n_terms)
        full = self.layout.unstack(self._kept, lead=(TERM, terms), units="")
        variables = {}
        for name, sl in zip(self.layout.names, self.layout.slices, strict=True):
            block = self._kept[:, sl]
            da = full[name]
            if (block == block[:, :1]).all():
                da = xr.DataArray(block[:, 0], dims=TERM, coords={TERM: terms}, attrs=da.attrs)
            variables[name] = da.assign_attrs(long_name=f"term kept in the expansion of {name}")
        ds = xr.Dataset(variables).assign_coords(term_label=(TERM, labels))
        return ds.assign_attrs(n_candidates=self.n_candidates)

    def degree(self) -> xr.Dataset:
        """The candidate degree of each output: the ``order`` setting, or the degree the
        corrected-LOO search chose (``max_order`` setting)."""
        return xr.Dataset(
            {
                name: xr.DataArray(
                    int(d), attrs={"units": "1", "long_name": f"total degree of {name}'s basis"}
                )
                for name, d in zip(self.layout.names, self._degree, strict=True)
            }
        )

    def _surrogate_points(self, n: int | None, seed: int | None) -> np.ndarray:
        n = self.quantile_samples if n is None else int(n)
        rng = np.random.default_rng(self.quantile_seed if seed is None else seed)
        return self.space.from_unit_cube(rng.random((self.space.dimension, n)))

    def quantile(
        self, q: float | Sequence[float], n_samples: int | None = None, seed: int | None = None
    ) -> xr.Dataset:
        """Quantiles from ``n_samples`` Monte Carlo samples of the surrogate (default: the method's
        ``quantile_samples`` and ``quantile_seed`` settings): the empirical quantiles of those
        samples (numpy's ``"linear"`` rule) at every step."""
        levels = quantile_levels(q)
        xi = self._surrogate_points(n_samples, seed)
        values = psur.quantiles(self.basis, self._c, xi, levels)
        return self.layout.unstack(values, lead=(QUANTILE, levels))

    def _stored_quantiles(self, q: Sequence[float]) -> xr.Dataset:
        """Quantiles for storage: from ``stored_quantile_samples`` surrogate samples (seed
        ``quantile_seed``), at ``stored_quantile_steps`` evenly spaced steps of the ``time`` dim
        (first and last included; all when 0, ``None`` or when there are fewer), NaN at the others.

        :meth:`quantile` at 10^5 samples and every step took 64 s for 5 outputs x 2000 steps and
        would take a quarter of an hour at 20 x 10,000: too much for a by-product of every study.
        """
        levels = quantile_levels(q)
        selected = np.zeros(self.layout.n_columns, dtype=bool)
        for sl, template in zip(self.layout.slices, self.layout.templates, strict=True):
            block = np.zeros(template.shape, dtype=bool)
            if TIME in template.dims:
                axis = template.dims.index(TIME)
                steps = thinned_steps(template.shape[axis], self.stored_quantile_steps)
                block[(slice(None),) * axis + (steps,)] = True
            else:
                block[...] = True
            selected[sl] = block.ravel()
        columns = np.flatnonzero(selected)
        xi = self._surrogate_points(self.stored_quantile_samples, self.quantile_seed)
        values = np.full((len(levels), self.layout.n_columns), np.nan)
        values[:, columns] = psur.quantiles(self.basis, self._c[:, columns], xi, levels)
        ds = self.layout.unstack(values, lead=(QUANTILE, levels))
        where = "every step"
        if self.stored_quantile_steps is not None:
            where = (
                f"at most {self.stored_quantile_steps} evenly spaced steps of '{TIME}' (first and last "
                "included), NaN at the others"
            )
        how = f"{self.stored_quantile_samples} surrogate samples (seed {self.quantile_seed}), {where}"
        for name in ds.data_vars:
            ds[name].attrs["quantiles_from"] = how
        return ds

    def final_samples(self, n_samples: int | None = None, seed: int | None = None) -> xr.Dataset:
        """``n_samples`` surrogate draws (default ``quantile_samples``, seed ``quantile_seed``)
        of every output at the last time step: only those columns are evaluated, so it is cheap
        whatever the series' length.

        Examples
        --------
        >>> from uqmob.methods import make_method
        >>> space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0, "upper": 1}})
        >>> method = make_method("pce", space, order=1)
        >>> design = method.design(seed=0)
        >>> t = xr.DataArray([0.0, 1.0], dims="time")
        >>> runs = xr.Dataset({"y": (2 * design["a"] * t).assign_attrs(units="m")})
        >>> draws = method.analyze(design, runs).final_samples(1000)["y"]  # y(t = 1) = 2 a
        >>> draws.dims, bool(draws.min() >= 0) and bool(draws.max() <= 2), round(float(draws.mean()), 1)
        (('sample',), True, 1.0)
        """
        n = self.quantile_samples if n_samples is None else int(n_samples)
        finals = []  # per output: its template at the last step, and those columns' indices
        for sl, template in zip(self.layout.slices, self.layout.templates, strict=True):
            index = xr.DataArray(np.arange(sl.start, sl.stop).reshape(template.shape), dims=template.dims)
            index = index.assign_coords(template.coords)
            finals.append(index.isel({TIME: -1}) if TIME in index.dims else index)
        columns = np.concatenate([f.values.ravel() for f in finals])
        xi = self._surrogate_points(n, self.quantile_seed if seed is None else seed)
        values = psur.evaluate(self.basis, self._c[:, columns], xi)  # (n, selected columns)
        variables, start = {}, 0
        for name, final, template in zip(self.layout.names, finals, self.layout.templates, strict=True):
            block = values[:, start : start + final.size].reshape(n, *final.shape)
            start += final.size
            variables[name] = xr.DataArray(
                block, dims=(SAMPLE, *final.dims), coords=final.coords, attrs=dict(template.attrs)
            )
        return xr.Dataset(variables)

    def probability_above(
        self, name: str, threshold: float, n_samples: int | None = None, seed: int | None = None
    ) -> xr.DataArray:
        self._check_output(name)
        index = self.layout.names.index(name)
        sl = self.layout.slices[index]
        xi = self._surrogate_points(n_samples, seed)
        p = psur.exceedance(self.basis, self._c[:, sl], xi, np.asarray(threshold))
        template = self.layout.templates[index]
        return xr.DataArray(
            p.reshape(template.shape), dims=template.dims, coords=template.coords, attrs={"units": "1"}
        )

    def surrogate(self, points: xr.Dataset) -> xr.Dataset:
        missing = [name for name in self.space.names if name not in points]
        if missing:
            raise UserInputError(f"surrogate points lack parameters {missing}; need {list(self.space.names)}")
        self.space.check_support(points, "surrogate points")
        xi = self.space.to_standard(points)
        values = psur.evaluate(self.basis, self._c, xi)
        coord = points[SAMPLE].values if SAMPLE in points.coords else np.arange(xi.shape[1])
        return self.layout.unstack(values, lead=(SAMPLE, coord))


__all__ = [
    "FINAL_QUANTILES",
    "PARAMETER",
    "QUANTILE",
    "PCEResult",
    "Result",
    "SampleResult",
    "UnsupportedQuery",
]
