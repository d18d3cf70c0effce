"""UQ methods: a design to run and an analysis of the runs, behind one interface.

``make_method(kind, space, **settings)`` builds a :class:`Method`:

``monte-carlo``, ``latin-hypercube``
    setting ``samples`` (int >= 2, required): the number of runs.
``pce``
    settings ``order`` (int >= 1, default 2, the paper's eq. 8; with ``max_order`` the first
    degree tried), ``design`` (``"srsm"`` (default), ``"monte-carlo"``, ``"latin-hypercube"`` or
    ``"sobol"``), ``samples`` (int, default ``None`` = twice the number of candidate terms at
    ``order``, the paper's rule), ``fit`` (``"ols"`` (default, the paper's least squares),
    ``"lars"`` or ``"omp"``: sparse, chosen by corrected leave-one-out), ``max_order`` (int >=
    ``order`` or ``None`` (default): search the degree from ``order`` to ``max_order`` per output,
    by corrected leave-one-out; needs a space-filling design, not ``"srsm"``), ``q_norm`` (float
    in (0, 1], default 1.0 = total degree: hyperbolic truncation of the candidates), and for
    surrogate-sampled quantiles ``quantile_samples`` (default 100000) and ``quantile_seed``
    (default 0). The quantiles :meth:`~uqmob.results.Result.to_dataset` stores are cheaper:
    ``stored_quantile_samples`` (default 10000) surrogate samples at ``stored_quantile_steps``
    (default 101; 0 or ``None`` = every step) evenly spaced steps of the ``time`` dim. See
    :mod:`uqmob.pce.selection`. ``allow_failed_runs`` (default ``false``): a failed design point
    makes the fit fail, naming the points and why; ``true`` fits on the successful runs (the
    runner then lists the dropped points among the study's warnings). ``sobol_bootstrap``
    (default 200; 0 = none): resamples of the runs, each refitted, behind the 95 % intervals of
    the Sobol indices at the last time step (:mod:`uqmob.sensitivity.bootstrap`); the result
    also gives second-order and closed indices
    (:class:`uqmob.sensitivity.pce_result.PCESensitivityResult`). ``target_loo`` (a number in
    (0, 1), default ``None``) makes the design adaptive: the study runner adds ``batch`` runs at a
    time (default half the first round's ``samples``) by ``extension`` (``"sobol"`` (default) or
    ``"d-optimal"``) until the worst LOO error at the last step is at most ``target_loo`` or
    ``max_runs`` (required then) is reached (:mod:`uqmob.adaptive_runs`).

``sobol-sampling``
    Saltelli's design and estimators, settings ``samples`` (base size N, required; N (d + 2)
    runs), ``design`` and ``bootstrap``: :mod:`uqmob.sensitivity.method`.
``kriging``
    Gaussian-process regression, settings ``samples`` (required), ``design``, ``kernel``,
    ``trend``, ``components``, ``restarts``, ``surrogate_samples``, ``sobol_samples``,
    ``quantile_seed``: :mod:`uqmob.kriging.method`.

``method.design(seed)`` gives the points to run; ``method.analyze(design, outputs)`` drops the
failed runs (:func:`uqmob.contract.ok_mask`), counts them, and returns a
:class:`~uqmob.results.Result`.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE, STATUS, is_real_number, ok_mask
from uqmob.designs import DESIGN_KINDS, make_design
from uqmob.errors import SimulationError, UserInputError, unknown_name_message
from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import Basis, number_of_terms
from uqmob.pce.fit import FITS, ColumnLayout
from uqmob.pce.selection import candidate_columns, fit_expansion
from uqmob.pce.statistics import deterministic
from uqmob.results import STORED_QUANTILE_SAMPLES, STORED_QUANTILE_STEPS, Result, SampleResult
from uqmob.sensitivity.bootstrap import DEFAULT_PCE_BOOTSTRAP
from uqmob.sensitivity.pce_result import PCESensitivityResult


@dataclass(frozen=True)
class Setting:
    """One setting of a method: default, a check, and the words for what is allowed."""

    default: Any
    check: Callable[[Any], bool]
    allowed: str
    required: bool = False


def _is_int(value: Any, low: int) -> bool:
    return bool(isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= low)


def _is_q_norm(value: Any) -> bool:
    return bool(is_real_number(value) and 0 < float(value) <= 1)


def _is_loo_target(value: Any) -> bool:
    return bool(is_real_number(value) and 0 < float(value) < 1)


_SAMPLES = Setting(None, lambda v: _is_int(v, 2), "an integer >= 2", required=True)
_PCE_SETTINGS = {
    "order": Setting(2, lambda v: _is_int(v, 1), "an integer >= 1"),
    "allow_failed_runs": Setting(False, lambda v: isinstance(v, bool), "true or false"),
    "design": Setting("srsm", lambda v: v in DESIGN_KINDS, "one of " + ", ".join(DESIGN_KINDS)),
    "samples": Setting(
        None, lambda v: v is None or _is_int(v, 1), "an integer >= the number of terms, or None"
    ),
    "fit": Setting("ols", lambda v: v in FITS, "one of " + ", ".join(FITS)),
    "max_order": Setting(
        None, lambda v: v is None or _is_int(v, 1), "an integer >= 1 (and >= order), or None"
    ),
    "q_norm": Setting(1.0, _is_q_norm, "a number in (0, 1] (1 = total degree)"),
    "quantile_samples": Setting(100_000, lambda v: _is_int(v, 10), "an integer >= 10"),
    "quantile_seed": Setting(0, lambda v: _is_int(v, 0), "an integer >= 0"),
    "stored_quantile_samples": Setting(STORED_QUANTILE_SAMPLES, lambda v: _is_int(v, 10), "an integer >= 10"),
    "stored_quantile_steps": Setting(
        STORED_QUANTILE_STEPS,
        lambda v: v is None or (_is_int(v, 0) and v == 0) or _is_int(v, 2),
        "an integer >= 2, or 0 or None (every step)",
    ),
    "sobol_bootstrap": Setting(
        DEFAULT_PCE_BOOTSTRAP, lambda v: _is_int(v, 0), "an integer >= 0 (0: no Sobol intervals)"
    ),
    # an adaptive design (uqmob.adaptive_runs): runs added in rounds until the LOO target or max_runs
    "target_loo": Setting(None, lambda v: v is None or _is_loo_target(v), "a number in (0, 1), or None"),
    "max_runs": Setting(None, lambda v: v is None or _is_int(v, 2), "an integer >= samples, or None"),
    "batch": Setting(None, lambda v: v is None or _is_int(v, 1), "an integer >= 1, or None"),
    "extension": Setting("sobol", lambda v: v in ("sobol", "d-optimal"), "one of sobol, d-optimal"),
}
_SOBOL_SAMPLING_SETTINGS = {
    "samples": Setting(
        None, lambda v: _is_int(v, 2), "an integer >= 2 (the base sample size N)", required=True
    ),
    "design": Setting("sobol", lambda v: v in ("sobol", "monte-carlo"), "one of sobol, monte-carlo"),
    "bootstrap": Setting(500, lambda v: _is_int(v, 0), "an integer >= 0 (0: no intervals)"),
}
_KRIGING_SETTINGS = {
    "samples": Setting(None, lambda v: _is_int(v, 3), "an integer >= 3", required=True),
    "design": Setting(
        "latin-hypercube",
        lambda v: v in ("latin-hypercube", "sobol", "monte-carlo"),
        "one of latin-hypercube, sobol, monte-carlo",
    ),
    "kernel": Setting(
        "matern-5/2",
        lambda v: v in ("matern-5/2", "matern-3/2", "squared-exponential"),
        "one of matern-5/2, matern-3/2, squared-exponential",
    ),
    "trend": Setting("linear", lambda v: v in ("constant", "linear"), "one of constant, linear"),
    "components": Setting(
        None,
        lambda v: v is None or _is_int(v, 1),
        "an integer >= 1, or None (enough for 99.99 % of the variance)",
    ),
    "restarts": Setting(0, lambda v: _is_int(v, 0), "an integer >= 0"),
    "surrogate_samples": Setting(20_000, lambda v: _is_int(v, 100), "an integer >= 100"),
    "sobol_samples": Setting(4096, lambda v: _is_int(v, 16), "an integer >= 16"),
    "quantile_seed": Setting(0, lambda v: _is_int(v, 0), "an integer >= 0"),
}
SETTINGS: dict[str, dict[str, Setting]] = {
    "monte-carlo": {"samples": _SAMPLES},
    "latin-hypercube": {"samples": _SAMPLES},
    "pce": _PCE_SETTINGS,
    "sobol-sampling": _SOBOL_SAMPLING_SETTINGS,
    "kriging": _KRIGING_SETTINGS,
}
#: Names accepted by :func:`make_method`.
METHOD_KINDS = tuple(SETTINGS)


def resolve_settings(kind: str, settings: Mapping[str, Any]) -> dict[str, Any]:
    """Check ``settings`` of method ``kind`` and fill in defaults; all problems in one error.

    Examples
    --------
    >>> resolve_settings("pce", {"order": 3})["design"]
    'srsm'
    >>> try:
    ...     resolve_settings("pce", {"oder": 3})
    ... except UserInputError as err:
    ...     print(str(err).split(';')[0])
    pce: unknown setting 'oder' (did you mean 'order'?)
    """
    if kind not in SETTINGS:
        raise UserInputError(unknown_name_message("method", kind, SETTINGS))
    spec = SETTINGS[kind]
    problems = []
    for name, value in settings.items():
        if name not in spec:
            problems.append(unknown_name_message("setting", name, spec))
        elif not spec[name].check(value):
            problems.append(f"setting {name} = {value!r}: must be {spec[name].allowed}")
    for name, setting in spec.items():
        if setting.required and name not in settings:
            problems.append(f"setting {name!r} is required: {setting.allowed}")
    if problems:
        raise UserInputError("\n".join(f"{kind}: {p}" for p in problems))
    resolved = {name: settings.get(name, setting.default) for name, setting in spec.items()}
    resolved = {k: (int(v) if isinstance(v, np.integer) else v) for k, v in resolved.items()}
    if "q_norm" in resolved:
        resolved["q_norm"] = float(resolved["q_norm"])
    return resolved


class Method(ABC):
    """A UQ method over a parameter space: what to run and how to analyse it."""

    kind: str

    def __init__(self, kind: str, space: ParameterSpace, settings: dict[str, Any]) -> None:
        self.kind = kind
        self.space = space
        self.settings = settings

    def __repr__(self) -> str:
        settings = ", ".join(f"{k}={v!r}" for k, v in self.settings.items())
        return f"{type(self).__name__}({self.kind!r}, {settings})"

    @property
    @abstractmethod
    def n_runs(self) -> int:
        """The planned number of model runs."""

    @abstractmethod
    def design(self, seed: int) -> xr.Dataset:
        """The points to run, reproducible from ``seed`` (see :func:`uqmob.designs.make_design`)."""

    @abstractmethod
    def analyze(self, design: xr.Dataset, outputs: xr.Dataset) -> Result:
        """Statistics of the successful runs of ``design`` whose results are ``outputs``."""

    # -- shared by every method -------------------------------------------------------------------
    def _successful(self, design: xr.Dataset, outputs: xr.Dataset) -> tuple[xr.Dataset, xr.Dataset, int]:
        """The design and numeric outputs of the ok runs, aligned on ``sample``, and the failure count."""
        if SAMPLE not in outputs.dims:
            raise SimulationError(f"the outputs have no {SAMPLE!r} dim (dims: {list(outputs.dims)})")
        n_design = design.sizes[SAMPLE]
        if SAMPLE not in outputs.coords:
            if outputs.sizes[SAMPLE] != n_design:
                raise SimulationError(
                    f"the outputs have {outputs.sizes[SAMPLE]} samples and no sample coordinate; "
                    f"the design has {n_design}"
                )
            outputs = outputs.assign_coords({SAMPLE: design[SAMPLE].values})
        extra = np.setdiff1d(outputs[SAMPLE].values, design[SAMPLE].values)
        if extra.size:
            raise SimulationError(
                f"the outputs have samples that are not in the design: {extra[:5].tolist()}"
            )
        numeric = [
            name
            for name, var in outputs.data_vars.items()
            if name != STATUS
            and SAMPLE in var.dims
            and (np.issubdtype(var.dtype, np.number) or var.dtype == bool)
        ]
        if not numeric:
            raise SimulationError("the outputs have no numeric variable with a 'sample' dim")
        keep = [*numeric, STATUS] if STATUS in outputs else numeric
        outputs = outputs[keep]
        mask = ok_mask(outputs)
        good = outputs[SAMPLE].values[mask.values]
        outputs = outputs[numeric].sel({SAMPLE: good})
        outputs = xr.Dataset(
            {name: var.astype(float) if var.dtype == bool else var for name, var in outputs.data_vars.items()}
        )
        # Per-sample labels are not outputs; drop them so statistics have clean coordinates.
        drop = [c for c in outputs.coords if c != SAMPLE and SAMPLE in outputs[c].dims]
        outputs = outputs.drop_vars(drop)
        return design.sel({SAMPLE: good}), outputs, n_design - len(good)


class SamplingMethod(Method):
    """Monte Carlo or Latin hypercube sampling: statistics straight from the runs.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0, "upper": 1}})
    >>> method = make_method("latin-hypercube", space, samples=100)
    >>> design = method.design(seed=0)
    >>> outputs = xr.Dataset({"y": ("sample", 2 * design["a"].values, {"units": "m"})})
    >>> result = method.analyze(design, outputs)
    >>> round(float(result.mean()["y"]), 2), result.n_failed
    (1.0, 0)
    """

    @property
    def n_runs(self) -> int:
        return int(self.settings["samples"])

    def design(self, seed: int) -> xr.Dataset:
        return make_design(self.kind, self.space, self.n_runs, seed)

    def analyze(self, design: xr.Dataset, outputs: xr.Dataset) -> Result:
        _, ok, n_failed = self._successful(design, outputs)
        n_ok = ok.sizes[SAMPLE]
        if n_ok < 2:
            raise SimulationError(
                f"{self.kind}: only {n_ok} of {design.sizes[SAMPLE]} runs succeeded; "
                "statistics need at least 2"
            )
        return SampleResult(self.kind, ok, design.sizes[SAMPLE], n_failed, self.settings)


class PCEMethod(Method):
    """Polynomial chaos expansion (SRSM) of total degree ``order``, by least squares or sparse.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping(
    ...     {
    ...         "a": {"distribution": "normal", "mean": 1.0, "std": 0.5},
    ...         "b": {"distribution": "normal", "mean": 0.0, "std": 1.0},
    ...     }
    ... )
    >>> method = make_method("pce", space)
    >>> method.n_runs
    12
    >>> design = method.design(seed=0)
    >>> y = design["a"] * design["b"] + design["a"] ** 2
    >>> result = method.analyze(design, xr.Dataset({"y": y.assign_attrs(units="1")}))
    >>> round(float(result.mean()["y"]), 10), round(float(result.var()["y"]), 10)
    (1.25, 2.375)

    A sparse fit with the degree chosen from 1 to 6:

    >>> method = make_method("pce", space, fit="omp", order=1, max_order=6, design="sobol", samples=32)
    >>> design = method.design(seed=0)
    >>> y = (design["a"] * design["b"]).assign_attrs(units="1")
    >>> result = method.analyze(design, xr.Dataset({"y": y}))
    >>> kept = result.kept_terms()["y"]
    >>> int(result.degree()["y"]), kept.term_label[kept].values.tolist()
    (2, ['1', 'P1[b]', 'P1[a] P1[b]'])
    """

    def __init__(self, kind: str, space: ParameterSpace, settings: dict[str, Any]) -> None:
        super().__init__(kind, space, settings)
        order, max_order = settings["order"], settings["max_order"]
        problems = []
        if max_order is not None and max_order < order:
            problems.append(
                f"setting max_order = {max_order}: must be >= order = {order} (the first degree tried)"
            )
        if max_order is not None and settings["design"] == "srsm":
            problems.append(
                f"setting max_order = {max_order}: the degree search needs a space-filling design; the "
                "'srsm' collocation points are built for one order (the roots of the degree order + 1 "
                "polynomials, where higher terms vanish): set design = 'latin-hypercube', 'sobol' or "
                "'monte-carlo'"
            )
        problems += adaptive_setting_problems(settings)
        top = max(order, max_order or order)
        if number_of_terms(space.dimension, top) > MAX_CANDIDATE_TERMS:
            setting = "order" if max_order is None else "max_order"
            problems.append(
                f"setting {setting} = {top}: a total-degree-{top} basis in {space.dimension} parameters has "
                f"{number_of_terms(space.dimension, top)} terms, more than {MAX_CANDIDATE_TERMS} (the design "
                "matrix would not fit in memory): lower it"
            )
        if problems:
            raise UserInputError("\n".join(f"pce: {p}" for p in problems))
        #: Every term any degree may use; a result keeps the subset its fits chose.
        self.candidates = Basis(space, max(order, max_order or order))
        self.n_start_terms = int(
            candidate_columns(self.candidates.multi_indices, order, settings["q_norm"]).sum()
        )
        self.min_runs = self.n_start_terms if settings["fit"] == "ols" else MIN_SPARSE_RUNS
        samples = settings["samples"]
        if samples is not None and samples < self.min_runs:
            raise UserInputError(f"pce: setting samples = {samples}: must be >= {self._runs_needed()}")
        if settings.get("max_runs") is not None and settings["max_runs"] < self.n_runs:
            raise UserInputError(
                f"pce: setting max_runs = {settings['max_runs']}: must be >= the {self.n_runs} runs of the "
                "first round (samples, or twice the terms at order when samples is not given)"
            )
        if settings.get("target_loo") is None:
            # a fixed design: its settings (stored with the results, shown in the report) stay as
            # they were before adaptive designs existed
            self.settings = {k: v for k, v in settings.items() if k not in ADAPTIVE_SETTINGS}

    def _runs_needed(self) -> str:
        order = self.settings["order"]
        if self.settings["fit"] == "ols":
            return (
                f"the {self.n_start_terms} terms of an order-{order} expansion in "
                f"{self.space.dimension} parameters (least squares)"
            )
        return f"{MIN_SPARSE_RUNS} (a sparse fit needs runs left for its leave-one-out error)"

    @property
    def basis(self) -> Basis:
        """The candidate basis (all terms a fit may keep)."""
        return self.candidates

    @property
    def n_runs(self) -> int:
        samples = self.settings["samples"]
        return int(samples) if samples is not None else 2 * self.n_start_terms

    def design(self, seed: int) -> xr.Dataset:
        return make_design(
            self.settings["design"], self.space, self.n_runs, seed, order=self.settings["order"]
        )

    def analyze(self, design: xr.Dataset, outputs: xr.Dataset) -> Result:
        design_ok, ok, n_failed = self._successful(design, outputs)
        n_ok = ok.sizes[SAMPLE]
        if n_failed and not self.settings["allow_failed_runs"]:
            # A fit on the points left is a fit on another design (an SRSM design loses the
            # collocation points it was built from), and the inputs where the model fails are
            # exactly those its statistics then leave out: refuse, unless asked for.
            failed = failed_points(design, outputs)
            shown = "; ".join(failed[:5]) + (f"; and {len(failed) - 5} more" if len(failed) > 5 else "")
            raise SimulationError(
                f"pce: {n_failed} of {design.sizes[SAMPLE]} design points failed: {shown}. A PCE "
                "fitted on the rest would silently describe another design; make the inputs stay "
                "where the model runs (uqmob validate reports the mass outside a parameter's valid "
                "range) or set allow_failed_runs = true to fit on the successful runs"
            )
        if n_ok < self.min_runs:
            raise SimulationError(
                f"pce: only {n_ok} of {design.sizes[SAMPLE]} runs succeeded ({n_failed} failed); "
                + (
                    f"an order-{self.settings['order']} expansion in {self.space.dimension} parameters "
                    f"needs at least {self.n_start_terms}"
                    if self.settings["fit"] == "ols"
                    else f"a sparse fit needs at least {MIN_SPARSE_RUNS}"
                )
            )
        names: tuple[Hashable, ...] = tuple(ok.data_vars)
        y, layout = ColumnLayout.stack(ok, names)
        psi = self.candidates.evaluate(self.space.to_standard(design_ok))
        s = self.settings
        fit = fit_expansion(
            psi,
            self.candidates.multi_indices,
            y,
            layout.slices,
            s["fit"],
            s["order"],
            s["max_order"],
            s["q_norm"],
        )
        # Keep only terms some column uses: a 680-term candidate set would make surrogate sampling
        # (quantiles, probabilities) evaluate mostly zero columns.
        used = np.flatnonzero(fit.kept.any(axis=1))
        coefficients = fit.coefficients[used]
        is_deterministic = deterministic(y, layout.slices)
        return PCESensitivityResult(
            self.space,
            self.candidates.subset(used),
            layout,
            coefficients,
            np.where(is_deterministic, np.nan, fit.loo_error),
            is_deterministic,
            design.sizes[SAMPLE],
            n_failed,
            self.settings,
            kept=fit.kept[used],
            degree=fit.degree,
            n_candidates=self.candidates.n_terms,
            psi=psi[:, used],  # kept for the bootstrap intervals of the Sobol indices
            y=y,
        )


#: The PCE settings of an adaptive design (kept in ``Method.settings`` only when ``target_loo`` is set).
ADAPTIVE_SETTINGS = ("target_loo", "max_runs", "batch", "extension")


def adaptive_setting_problems(settings: Mapping[str, Any]) -> list[str]:
    """What is wrong with a PCE's ``target_loo``, ``max_runs``, ``batch`` and ``extension`` together.

    ``target_loo`` makes the design adaptive (:mod:`uqmob.adaptive_runs`): it needs a run budget
    ``max_runs`` and a space-filling first design; the other three mean nothing without it.

    Examples
    --------
    >>> base = {"design": "sobol", "target_loo": 1e-3, "max_runs": None, "batch": None, "extension": "sobol"}
    >>> adaptive_setting_problems(base)
    ['setting target_loo = 0.001: needs max_runs, the most runs the search may make (an integer >= samples)']
    >>> adaptive_setting_problems({**base, "max_runs": 100})
    []
    """
    target = settings.get("target_loo")
    if target is None:
        given = [k for k in ("max_runs", "batch") if settings.get(k) is not None]
        given += ["extension"] if settings.get("extension", "sobol") != "sobol" else []
        return [f"setting {k} = {settings[k]!r}: needs target_loo (an adaptive design)" for k in given]
    problems = []
    if settings.get("max_runs") is None:
        problems.append(
            f"setting target_loo = {target!r}: needs max_runs, the most runs the search may make "
            "(an integer >= samples)"
        )
    if settings.get("design") == "srsm":
        problems.append(
            f"setting target_loo = {target!r}: an adaptive design grows a space-filling design; the "
            "'srsm' collocation points are built for one order: set design = 'sobol' (or "
            "'latin-hypercube' or 'monte-carlo' with extension = 'd-optimal')"
        )
    elif settings.get("extension") == "sobol" and settings.get("design") != "sobol":
        problems.append(
            f"setting extension = 'sobol' with design = {settings.get('design')!r}: the Sobol' extension "
            "continues a Sobol' design; set design = 'sobol', or extension = 'd-optimal'"
        )
    return problems


def failed_points(design: xr.Dataset, outputs: xr.Dataset) -> list[str]:
    """Each failed run as ``"sample 3 (cohesion = -23.9): <reason>"``, in design order.

    Examples
    --------
    >>> design = xr.Dataset({"c": ("sample", [1.0, -2.0])}, coords={"sample": [0, 1]})
    >>> outputs = xr.Dataset({"y": ("sample", [1.0, np.nan]), "status": ("sample", ["ok", "ok"])})
    >>> failed_points(design, outputs)
    ['sample 1 (c = -2): non-finite output']
    """
    from uqmob.contract import failure_reasons

    outputs = (
        outputs.assign_coords({SAMPLE: design[SAMPLE].values}) if SAMPLE not in outputs.coords else outputs
    )
    reasons = dict(zip(outputs[SAMPLE].values.tolist(), failure_reasons(outputs), strict=True))
    lines = []
    for label in design[SAMPLE].values.tolist():
        reason = reasons.get(label, "no result")
        if reason == "ok":
            continue
        point = ", ".join(
            f"{name} = {float(design[name].sel({SAMPLE: label})):.4g}" for name in design.data_vars
        )
        lines.append(f"sample {label} ({point}): {reason}")
    return lines


#: Largest candidate basis (total-degree terms) a PCE may build: degree 9 in 8 inputs is 24 310.
MAX_CANDIDATE_TERMS = 30_000

#: Fewest successful runs a sparse fit accepts (one term and the constant, with a run left over).
MIN_SPARSE_RUNS = 3


_CLASSES: dict[str, type[Method]] = {
    "monte-carlo": SamplingMethod,
    "latin-hypercube": SamplingMethod,
    "pce": PCEMethod,
}
#: Methods defined in their own subpackages, imported when first built (they subclass Method).
_LAZY_CLASSES: dict[str, str] = {
    "sobol-sampling": "uqmob.sensitivity.method:SobolSamplingMethod",
    "kriging": "uqmob.kriging.method:KrigingMethod",
}


def method_class(kind: str) -> type[Method]:
    """The :class:`Method` subclass of ``kind``; a :class:`UserInputError` if unknown."""
    if kind in _CLASSES:
        return _CLASSES[kind]
    if kind not in _LAZY_CLASSES:
        raise UserInputError(unknown_name_message("method", kind, [*_CLASSES, *_LAZY_CLASSES]))
    module, name = _LAZY_CLASSES[kind].split(":")
    cls: type[Method] = getattr(importlib.import_module(module), name)
    return cls


def make_method(kind: str, space: ParameterSpace, **settings: Any) -> Method:
    """Build the method ``kind`` over ``space`` with checked ``settings``.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "normal", "mean": 0, "std": 1}})
    >>> make_method("pce", space, order=3).n_runs
    8
    >>> make_method("monte-carlo", space, samples="many")
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: monte-carlo: setting samples = 'many': must be an integer >= 2
    """
    return method_class(kind)(kind, space, resolve_settings(kind, settings))
