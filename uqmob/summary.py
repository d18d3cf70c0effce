"""``DIR/summary.json``: the machine-readable result of a study.

Schema (documented in ``docs/study-files.md``)::

    {"study": str, "backend": str, "seed": int, "study_sha256": str,
     "warnings": [str],     # failed runs (how many, why), inputs partly outside their valid range
     "methods": {NAME: {"kind": str, "runs": int, "failed_runs": int, "reused_runs": int,
                        "wall_time_s": float, "simulation_time_s": float,
                        "final": {OUTPUT: {"units": str, "mean": V, "std": V,
                                           "quantiles": {LEVEL: V},
                                           # monte-carlo and latin-hypercube only:
                                           "mean_standard_error": V, "mean_interval_95": I,
                                           "std_standard_error": V, "std_interval_95": I,
                                           "quantile_interval_95": {LEVEL: I}}},
                        "ellipses": [{"probability", "center_x", "center_y", "semi_major",
                                      "semi_minor", "angle_deg",    # when x and y are reported
                                      "<key>_interval_95": I}],     # monte-carlo and lhs only
                        "sobol": {"first": {OUTPUT: {PARAMETER: V}}, "total": ...},   # pce only
                        "loo_error": {OUTPUT: V},                                     # pce only
                        # from Result.summary_extras() (uqmob.sensitivity, uqmob.kriging):
                        "sobol_interval_95": {"first": {OUTPUT: {PARAMETER: [lo, hi]}}, "total": ...},
                        "sobol_second": {OUTPUT: {PARAMETER: {PARAMETER: V}}},        # pce
                        "condition_number": float,                                    # pce
                        "kriging": {"kernel", "trend", "components", "kept_variance",
                                    "mean_predictive_std"},                           # kriging
                        # a pce with target_loo (uqmob.adaptive_runs), one item per round:
                        "loo_history": {"target_loo": float, "max_runs": int, "extension": str,
                                        "target_reached": bool, "runs": [int],
                                        "loo_error": [V], "degree": [int]},
                        # a pce when the study has random fields (uqmob.fields.grouped):
                        "sobol_grouped": {OUTPUT: {FIELD: V}}}},
     # only when the study has random-field parameters ([parameters.NAME] field = {...}):
     "fields": {FIELD: {"n_modes": int, "variance_captured": float, "kernel": str,
                        "correlation_length_m": float, "eigen_solver": str}},
     # only with [parameters_from_samples] (uqmob.sampled_inputs.summary_entry):
     "parameters_from_samples": {"file": str, "sha256": str, "draws": int, "parameters": [str],
                                 "monte_carlo": str, "marginals": str, "copula": str,
                                 "correlation": {NAME: {NAME: float}}}}

``V`` is a number at the last time step; for an output with other dims (``wheel``) a mapping by
coordinate value (wheel name); ``I`` is ``[low, high]``, a 95 % interval (per wheel: a mapping to
``[low, high]``), as every interval in the summary; ``LEVEL`` is ``"0.05"``, ``"0.25"``, ``"0.5"``,
``"0.75"``, ``"0.95"``. Non-finite numbers are ``null``. A method that failed while running has only
``{"kind": str, "error": str}``; the other methods are summarised as usual.
"""

from __future__ import annotations

import json
from typing import Any

import xarray as xr

from uqmob.adaptive_runs import loo_history_entry
from uqmob.contract import TERM, TIME
from uqmob.hazards.report import hazards_entry
from uqmob.results import FINAL_QUANTILES, PARAMETER, UnsupportedQuery
from uqmob.store import atomic_write_text, finite_or_none

SUMMARY = "summary.json"


def final_value(da: xr.DataArray) -> Any:
    """The value at the last time step: a number, or nested mappings by coordinate value.

    Integer data (counts) stay integers; other numbers are floats, ``None`` when not finite.

    Examples
    --------
    >>> da = xr.DataArray([[1.0, 2.0], [3.0, 4.0]], dims=("time", "wheel"),
    ...                   coords={"wheel": ["left", "right"]})
    >>> final_value(da)
    {'left': 3.0, 'right': 4.0}
    >>> final_value(xr.DataArray([True, False, True]).sum())
    2
    """
    if TIME in da.dims:
        da = da.isel({TIME: -1})
    return _nested(da)


def _nested(da: xr.DataArray) -> Any:
    if da.ndim == 0:
        if da.dtype.kind in "biu":
            return int(da)
        return finite_or_none(float(da))
    dim = da.dims[0]
    labels = da[dim].values if dim in da.coords else range(da.sizes[dim])
    return {str(label): _nested(da.isel({dim: i})) for i, label in enumerate(labels)}


def method_summary(run: Any, probabilities: tuple[float, ...], fields: Any = None) -> dict[str, Any]:
    """The ``methods[NAME]`` entry of one :class:`uqmob.runner.MethodRun` (``fields``: the study's)."""
    result = run.result
    mean, std = result.mean(), result.std()
    entry: dict[str, Any] = {
        "kind": run.kind,
        "runs": run.n_runs,
        "failed_runs": run.failed_runs,
        "reused_runs": run.reused_runs,
        "wall_time_s": finite_or_none(run.wall_time_s),
        "simulation_time_s": finite_or_none(run.simulation_time_s),
        "final": {
            str(name): {
                "units": str(mean[name].attrs.get("units", "")),
                "mean": final_value(mean[name]),
                "std": final_value(std[name]),
            }
            for name in result.output_names
        },
    }
    if "x" in result.output_names and "y" in result.output_names:
        ellipses = result.ellipses("x", "y", probabilities)
        if TIME in ellipses.dims:
            ellipses = ellipses.isel({TIME: -1})
        entry["ellipses"] = [
            {
                "probability": float(p),
                **{
                    key: finite_or_none(float(ellipses.sel(probability=p)[key]))
                    for key in ("center_x", "center_y", "semi_major", "semi_minor", "angle_deg")
                },
            }
            for p in ellipses["probability"].values
        ]
    add_distribution_and_uncertainty(entry, result, probabilities)
    # sobol_interval_95, sobol_second, ... of the methods that have them (uqmob.sensitivity, uqmob.kriging)
    entry.update(getattr(result, "summary_extras", dict)())
    entry.update(hazards_entry(run))  # "hazards" per hazard and "any", when the study has [[hazards]]
    entry.update(loo_history_entry(run))  # "loo_history": an adaptive PCE's rounds (uqmob.adaptive_runs)
    try:
        first, total, loo = result.sobol_first(), result.sobol_total(), result.loo_error()
    except UnsupportedQuery:
        return entry
    entry["sobol"] = {
        "first": {str(name): final_value(first[name].transpose(PARAMETER, ...)) for name in first.data_vars},
        "total": {str(name): final_value(total[name].transpose(PARAMETER, ...)) for name in total.data_vars},
    }
    entry["loo_error"] = {str(name): final_value(loo[name]) for name in loo.data_vars}
    if fields:  # each random field's modes as one group (uqmob.fields.grouped)
        from uqmob.fields.grouped import sobol_grouped_entry

        entry.update(sobol_grouped_entry(result, fields))
    # The structure the data supports: the degree each output was fitted with and how many of the
    # candidate terms it kept (all of them for least squares at a fixed degree).
    try:
        kept, degree = result.kept_terms(), result.degree()
    except UnsupportedQuery:  # a surrogate without expansion terms (kriging)
        return entry
    entry["degree"] = {str(name): int(degree[name]) for name in degree.data_vars}
    entry["kept_terms"] = {str(name): final_value(kept[name].sum(TERM)) for name in kept.data_vars}
    entry["candidate_terms"] = int(kept.attrs.get("n_candidates", kept.sizes[TERM]))
    return entry


def _bounds(interval: xr.DataArray) -> Any:
    """``[low, high]`` of an interval with a ``bound`` dim, the form every interval in summary.json
    takes (Sobol, hazards, calibration); for an output with other dims, a mapping to ``[low, high]``.

    Examples
    --------
    >>> da = xr.DataArray([[0.1, 0.2], [0.3, 0.4]], dims=("wheel", "bound"),
    ...                   coords={"wheel": ["fl", "fr"], "bound": ["lower", "upper"]})
    >>> _bounds(da)
    {'fl': [0.1, 0.2], 'fr': [0.3, 0.4]}
    """
    return _pair(final_value(interval.sel(bound="lower")), final_value(interval.sel(bound="upper")))


def _pair(low: Any, high: Any) -> Any:
    if isinstance(low, dict):
        return {key: _pair(low[key], high[key]) for key in low}
    return [low, high]


def _by_level(da: xr.DataArray, convert: Any = final_value) -> dict[str, Any]:
    """A mapping by quantile level (``"0.05"``, ...) of ``convert`` of each level's values."""
    return {f"{float(q):g}": convert(da.sel(quantile=q)) for q in da["quantile"].values}


def add_distribution_and_uncertainty(
    entry: dict[str, Any], result: Any, probabilities: tuple[float, ...]
) -> None:
    """Add to ``entry`` the final quantiles of every output and, for Monte Carlo and LHS, the
    sampling uncertainty of every statistic (keys in ``docs/study-files.md``).

    Every output's ``final`` entry gains ``quantiles`` (5, 25, 50, 75 and 95 %, of the runs or of
    the PCE's surrogate samples). A sampling method's entry also gains ``mean_standard_error``,
    ``mean_interval_95``, ``std_standard_error``, ``std_interval_95`` and
    ``quantile_interval_95``, and each ellipse ``<key>_interval_95`` for its centre, axes and
    angle; an interval is ``{"lower": V, "upper": V}``.
    """
    try:
        quantiles = result.final_quantiles(FINAL_QUANTILES)
    except UnsupportedQuery:  # a result without samples or a surrogate to draw from
        quantiles = None
    try:
        se, mean_iv = result.standard_error(), result.mean_interval()
        std_se, std_iv = result.std_standard_error(), result.std_interval()
        q_iv = result.quantile_interval(FINAL_QUANTILES)
    except UnsupportedQuery:
        se = None
    for name in result.output_names:
        final = entry["final"][str(name)]
        if quantiles is not None:
            final["quantiles"] = _by_level(quantiles[name])
        if se is None:
            continue
        final["mean_standard_error"] = final_value(se[name])
        final["mean_interval_95"] = _bounds(mean_iv[name])
        final["std_standard_error"] = final_value(std_se[name])
        final["std_interval_95"] = _bounds(std_iv[name])
        final["quantile_interval_95"] = _by_level(q_iv[name], _bounds)
    if se is None or "ellipses" not in entry:
        return
    intervals = result.ellipse_intervals("x", "y", probabilities)
    if TIME in intervals.dims:
        intervals = intervals.isel({TIME: -1})
    for ellipse in entry["ellipses"]:
        at = intervals.sel(probability=ellipse["probability"])
        for key in ("center_x", "center_y", "semi_major", "semi_minor", "angle_deg"):
            ellipse[f"{key}_interval_95"] = _bounds(at[key])


def summarize(study_run: Any) -> dict[str, Any]:
    """The whole summary of a :class:`uqmob.runner.StudyRun` as JSON-ready data."""
    study = study_run.study
    return {
        "study": study.name,
        "backend": study.backend,
        "seed": study.seed,
        "study_sha256": study.sha256,
        # what a reader must know before believing the numbers (failed runs, inputs near the
        # edge of their valid range): :attr:`uqmob.runner.StudyRun.warnings`
        "warnings": list(getattr(study_run, "warnings", [])),
        # scenario values the backend chose before the runs (a rover's dt_s for "auto")
        "chosen_scenario": dict(getattr(study_run, "chosen_scenario", {}) or {}),
        "methods": _methods(study_run),
        **_fields(study),
        **_drawn_inputs(study),
    }


def _drawn_inputs(study: Any) -> dict[str, Any]:
    """``{"parameters_from_samples": ...}`` for a study with inputs given as draws, else ``{}``."""
    if getattr(study, "samples", None) is None:
        return {}
    from uqmob.sampled_inputs import summary_entry

    return summary_entry(study)


def _fields(study: Any) -> dict[str, Any]:
    """``{"fields": ...}`` for a study with random-field parameters, else ``{}``."""
    if not getattr(study, "fields", None):
        return {}
    from uqmob.fields.grouped import fields_entry

    return fields_entry(study)


def _methods(study_run: Any) -> dict[str, Any]:
    """Every method in file order: its summary, or ``kind`` and ``error`` when it failed."""
    errors = getattr(study_run, "errors", {})
    kinds = getattr(study_run, "kinds", {})
    entries: dict[str, Any] = {}
    for spec in study_run.study.methods:
        if spec.name in study_run.methods:
            run = study_run.methods[spec.name]
            entries[spec.name] = method_summary(
                run, study_run.study.analysis.ellipse_probabilities, getattr(study_run.study, "fields", None)
            )
        elif spec.name in errors:
            entries[spec.name] = {"kind": kinds.get(spec.name, spec.kind), "error": errors[spec.name]}
    return entries


def write_summary(study_run: Any) -> dict[str, Any]:
    """Write ``DIR/summary.json`` atomically and return what was written."""
    summary = summarize(study_run)
    atomic_write_text(study_run.out_dir / SUMMARY, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return summary
