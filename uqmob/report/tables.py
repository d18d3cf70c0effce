"""The report's tables, each a :class:`pandas.DataFrame` built from a run study's results.

Every function returns ``(table, note)``: the table, or ``None`` with a note saying why it does
not apply (e.g. the backend has no ``x``/``y`` position). Values are at the last time step.
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from uqmob.contract import TIME, WHEEL
from uqmob.results import FINAL_QUANTILES, PARAMETER, UnsupportedQuery
from uqmob.study import Study

Table = tuple[pd.DataFrame | None, str]

#: Table IV of the paper: vehicle orientation and the slip of one wheel.
TABLE_IV = (("roll", "Roll"), ("yaw", "Yaw"), ("slip_ratio", "Slip ratio"), ("slip_angle", "Slip angle"))


#: Answers of result queries the report asks for more than once, per result object (a result does not
#: change once made): Table IV alone asked for each method's standard errors once per quantity.
_ANSWERS: weakref.WeakKeyDictionary[Any, dict[tuple[Any, ...], tuple[bool, Any]]]
_ANSWERS = weakref.WeakKeyDictionary()


def ask(result: Any, query: str, *args: Any) -> Any:
    """``getattr(result, query)(*args)``, computed once per result and arguments (an
    :class:`~uqmob.results.UnsupportedQuery` too is raised again, not re-computed).

    The answer is shared: callers select from it, never change it.

    Examples
    --------
    >>> class Counting:
    ...     calls = 0
    ...     def double(self, x):
    ...         self.calls += 1
    ...         return 2 * x
    >>> r = Counting()
    >>> ask(r, "double", [1, 2]), ask(r, "double", [1, 2]), r.calls
    ([1, 2, 1, 2], [1, 2, 1, 2], 1)
    """
    key = (query, *(tuple(a) if isinstance(a, list) else a for a in args))
    try:
        answers = _ANSWERS.setdefault(result, {})
        hash(key)
    except TypeError:  # not weakly referable, or arguments that are not hashable: no memory
        return getattr(result, query)(*args)
    if key not in answers:
        try:
            answers[key] = (True, getattr(result, query)(*args))
        except UnsupportedQuery as exc:
            answers[key] = (False, exc)
    ok, answer = answers[key]
    if not ok:
        raise answer
    return answer


def reference_method(study_run: Any) -> str | None:
    """The first Monte Carlo method (the paper's reference), else None."""
    return next((name for name, run in study_run.methods.items() if run.kind == "monte-carlo"), None)


def chosen_wheel(study: Study, da: xr.DataArray) -> str | None:
    """``[analysis].wheel``, or the first wheel of ``da``."""
    if WHEEL not in da.dims:
        return None
    return study.analysis.wheel or str(da[WHEEL].values[0])


def _final(da: xr.DataArray, wheel: str | None = None) -> xr.DataArray:
    if TIME in da.dims:
        da = da.isel({TIME: -1})
    if wheel is not None and WHEEL in da.dims:
        da = da.sel({WHEEL: wheel})
    return da


def timing_table(study_run: Any) -> Table:
    """Table III: runs, times and the speed-up against Monte Carlo, per method."""
    ref = reference_method(study_run)
    ref_time = study_run.methods[ref].simulation_time_s if ref else math.nan
    rows = []
    for name, run in study_run.methods.items():
        rows.append(
            {
                "method": name,
                "kind": run.kind,
                "runs": run.n_runs,
                "failed runs": run.failed_runs,
                "reused runs": run.reused_runs,
                "simulation time [s]": run.simulation_time_s,
                "wall time [s]": run.wall_time_s,
                "speed-up vs Monte Carlo": ref_time / run.simulation_time_s
                if ref and run.simulation_time_s > 0
                else math.nan,
            }
        )
    note = (
        "Simulation time is the compute time of the method's runs summed over runs (reused runs keep "
        "the time they took), so it does not depend on the executor; wall time is this invocation's."
    )
    if ref is None:
        note += " No Monte Carlo method in the study: no speed-up column."
        return pd.DataFrame(rows).drop(columns="speed-up vs Monte Carlo"), note
    return pd.DataFrame(rows), note + f" Speed-up is against {ref!r}."


def standard_errors(result: Any) -> tuple[xr.Dataset, xr.Dataset] | None:
    """The standard errors of the mean and of the std of a sampling method, else None."""
    try:
        return ask(result, "standard_error"), ask(result, "std_standard_error")
    except UnsupportedQuery:
        return None


def _time_flags(study_run: Any) -> list[bool]:
    return [
        TIME in da.dims for run in study_run.methods.values() for da in run.result.mean().data_vars.values()
    ]


def has_time(study_run: Any) -> bool:
    """Whether any reported output is a time series."""
    return any(_time_flags(study_run))


def at_the_end(study_run: Any) -> str:
    """Where the tables take their values: "at the last time step" where every output is a time
    series, "final values (...)" where only some are, "the outputs' values" where none is."""
    flags = _time_flags(study_run)
    if flags and all(flags):
        return "At the last time step"
    return "Final values (a time series' at its last time step)" if any(flags) else "The outputs' values"


def final_statistics_table(study_run: Any) -> Table:
    """Mean and standard deviation of every reported output at the last time step, per method,
    with their standard errors for Monte Carlo and Latin hypercube."""
    rows: dict[str, dict[str, Any]] = {}
    for name, run in study_run.methods.items():
        mean, std = run.result.mean(), run.result.std()
        errors = standard_errors(run.result)
        for output in run.result.output_names:
            m, s = _final(mean[output]), _final(std[output])
            units = mean[output].attrs.get("units", "")
            labels = [str(v) for v in m[WHEEL].values] if WHEEL in m.dims else [None]
            for label in labels:
                mv = m.sel({WHEEL: label}) if label else m
                sv = s.sel({WHEEL: label}) if label else s
                if mv.ndim:  # other dims: not tabulated
                    continue
                key = f"{output}[{label}]" if label else str(output)
                row = rows.setdefault(key, {"output": key, "units": units})
                row[f"{name} mean"] = float(mv)
                if errors is not None:
                    row[f"{name} mean s.e."] = float(_final(errors[0][output], label))
                row[f"{name} std"] = float(sv)
                if errors is not None:
                    row[f"{name} std s.e."] = float(_final(errors[1][output], label))
    if not rows:
        return None, "No scalar outputs to tabulate."
    note = at_the_end(study_run) + "."
    if any(standard_errors(run.result) is not None for run in study_run.methods.values()):
        note += " " + SE_NOTE
    return pd.DataFrame(list(rows.values())), note


#: What the standard errors of the sampling methods are (one sentence the tables share).
SE_NOTE = (
    "s.e.: the standard error of a Monte Carlo or Latin hypercube estimate, its sampling uncertainty "
    "(mean: s / sqrt(n); std: from the fourth moment); about 95 % of repeated studies would fall within "
    "2 s.e. A PCE's numbers have no sampling error, only the surrogate's (its LOO error)."
)


def distribution_table(
    study_run: Any, draws: dict[str, xr.Dataset], outputs: list[tuple[str, str | None]]
) -> Table:
    """Quantiles of every output at the last time step, per method; for Monte Carlo and LHS with
    their 95 % bootstrap intervals (rows ``95 % lower`` and ``95 % upper``)."""
    levels = list(FINAL_QUANTILES)
    rows = []
    intervals: dict[str, xr.Dataset | None] = {}  # every output's, bootstrapped once per method
    for output, wheel in outputs:
        label = f"{output}[{wheel}]" if wheel else output
        for name, ds in draws.items():
            if output not in ds:
                continue
            da = ds[output].sel({WHEEL: wheel}) if wheel is not None else ds[output]
            q = da.quantile(levels, dim="sample").values
            kind = study_run.methods[name].kind
            base = {"output": label, "units": str(ds[output].attrs.get("units", "")), "method": name}
            rows.append({**base, "from": _source(kind, da), **_quantile_cells(q)})
            if name not in intervals:
                try:
                    intervals[name] = ask(study_run.methods[name].result, "quantile_interval", levels)
                except UnsupportedQuery:
                    intervals[name] = None
            found = intervals[name]
            if found is None:
                continue
            interval = _final(found[output], wheel)
            for bound in ("lower", "upper"):
                cells = _quantile_cells(interval.sel(bound=bound).values)
                rows.append({**base, "from": f"95 % {bound}", **cells})
    if not rows:
        return None, "No scalar outputs to tabulate."
    return pd.DataFrame(rows), (
        f"{at_the_end(study_run)}: quantiles of the runs (Monte Carlo, Latin hypercube), with the 95 % "
        "percentile-bootstrap interval of each (1000 resamples, seeded), or of samples of a PCE's surrogate."
    )


def _source(kind: str, da: xr.DataArray) -> str:
    n = da.sizes.get("sample", 0)
    return f"{n} surrogate samples" if kind == "pce" else f"{n} runs"


def _quantile_cells(values: Any) -> dict[str, float]:
    return {f"{q:.0%}": float(v) for q, v in zip(FINAL_QUANTILES, np.asarray(values).ravel(), strict=True)}


def orientation_slip_table(study_run: Any) -> Table:
    """Table IV: roll, yaw, slip ratio and slip angle of the chosen wheel: mean and 2 sigma."""
    first = next(iter(study_run.methods.values()))
    names = first.result.output_names
    missing = [key for key, _ in TABLE_IV if key not in names]
    if missing:
        return None, (
            f"Table IV (orientation and wheel slip) omitted: the reported outputs lack {', '.join(missing)}."
        )
    mean0 = first.result.mean()
    wheel = chosen_wheel(study_run.study, mean0["slip_ratio"])
    rows = []
    for key, label in TABLE_IV:
        row: dict[str, Any] = {
            "quantity": label + (f" ({wheel})" if key.startswith("slip") and wheel else ""),
            "units": mean0[key].attrs.get("units", ""),
        }
        for name, run in study_run.methods.items():
            errors = standard_errors(run.result)
            row[f"{name} mean"] = float(_final(run.result.mean()[key], wheel))
            if errors is not None:
                row[f"{name} mean s.e."] = float(_final(errors[0][key], wheel))
            row[f"{name} 2 sigma"] = 2 * float(_final(run.result.std()[key], wheel))
            if errors is not None:
                row[f"{name} 2 sigma s.e."] = 2 * float(_final(errors[1][key], wheel))
        rows.append(row)
    note = f"At the last time step; slip of wheel {wheel!r}."
    if any(standard_errors(run.result) is not None for run in study_run.methods.values()):
        note += " " + SE_NOTE
    return pd.DataFrame(rows), note


def position_ellipses(result: Any, probabilities: Any, among: Any = ()) -> xr.Dataset:
    """``result.ellipses("x", "y", probabilities)``, cut from one computation for these and the
    ``among`` probabilities in ascending order (each probability's ellipses are computed on their own,
    so the numbers are the same), so that tables and figures asking in any order share it.

    Examples
    --------
    >>> from uqmob.ellipses import confidence_ellipses
    >>> class Moments:
    ...     def ellipses(self, x, y, probabilities):
    ...         return confidence_ellipses(0.0, 0.0, 4.0, 1.0, 0.5, probabilities)
    >>> r = Moments()
    >>> cut = position_ellipses(r, [0.95, 0.68]).semi_major.values
    >>> bool((cut == r.ellipses("x", "y", [0.95, 0.68]).semi_major.values).all())
    True
    """
    wanted = [float(p) for p in np.atleast_1d(np.asarray(probabilities, dtype=float))]
    every = tuple(sorted({*wanted, *(float(p) for p in among)}))
    return ask(result, "ellipses", "x", "y", every).sel(probability=wanted)


def final_ellipses(run: Any, probabilities: tuple[float, ...]) -> xr.Dataset:
    """The final-position ellipses of one method."""
    ellipses = position_ellipses(run.result, probabilities)
    return ellipses.isel({TIME: -1}) if TIME in ellipses.dims else ellipses


def has_position(study_run: Any) -> bool:
    return all(
        "x" in run.result.output_names and "y" in run.result.output_names
        for run in study_run.methods.values()
    )


def centre_standard_error(run: Any) -> float:
    """How far a sampling method's final mean position lies from the true one, rms: the square
    root of ``(s_x^2 + s_y^2) / n``; NaN for a PCE (no sampling error)."""
    errors = standard_errors(run.result)
    if errors is None:
        return math.nan
    return math.hypot(float(_final(errors[0]["x"])), float(_final(errors[0]["y"])))


def final_position_table(study_run: Any) -> Table:
    """Final mean position and ellipses of each method, its distance from the reference method,
    and the reference's own sampling uncertainty next to it."""
    if not has_position(study_run):
        return None, "Final-position comparison omitted: the reported outputs lack x and y."
    probabilities = study_run.study.analysis.ellipse_probabilities
    ref = reference_method(study_run) or next(iter(study_run.methods))
    ref_e = final_ellipses(study_run.methods[ref], probabilities)
    ref_se = centre_standard_error(study_run.methods[ref])
    rows = []
    for name, run in study_run.methods.items():
        e = final_ellipses(run, probabilities)
        first = e.isel(probability=0)
        cx, cy = float(first.center_x), float(first.center_y)
        dx = cx - float(ref_e.isel(probability=0).center_x)
        dy = cy - float(ref_e.isel(probability=0).center_y)
        row: dict[str, Any] = {
            "method": name,
            "mean x [m]": cx,
            "mean y [m]": cy,
            f"distance to {ref} [m]": math.hypot(dx, dy),
            f"{ref} mean s.e. [m]": ref_se,
            "own mean s.e. [m]": centre_standard_error(run),
        }
        for p in probabilities:
            ep = e.sel(probability=p)
            row[f"semi-major {p:g} [m]"] = float(ep.semi_major)
            row[f"semi-minor {p:g} [m]"] = float(ep.semi_minor)
            row[f"angle {p:g} [deg]"] = float(ep.angle_deg)
        rows.append(row)
    note = (
        f"Differences are against {ref!r}. Mean s.e.: the rms distance of a sampling method's final mean "
        "position from the true one, sqrt((s_x^2 + s_y^2) / n). A distance to "
        f"{ref!r} below about 2.5 sqrt(s.e.({ref})^2 + own s.e.^2) (the 95 % radius of a round 2-D normal) "
        "is within the sampling error. NaN: a PCE, no sampling error."
    )
    if math.isnan(ref_se):
        note = f"Differences are against {ref!r} (a PCE: no sampling error)."
    return pd.DataFrame(rows), note


def ellipse_intervals_table(study_run: Any) -> Table:
    """95 % bootstrap intervals of the final ellipses of every Monte Carlo and LHS method."""
    if not has_position(study_run):
        return None, "No x and y."
    probabilities = study_run.study.analysis.ellipse_probabilities
    rows = []
    for name, run in study_run.methods.items():
        try:
            intervals = run.result.ellipse_intervals("x", "y", probabilities)
        except UnsupportedQuery:
            continue
        estimate = final_ellipses(run, probabilities)
        if TIME in intervals.dims:
            intervals = intervals.isel({TIME: -1})
        for p in probabilities:
            at, est = intervals.sel(probability=p), estimate.sel(probability=p)
            row: dict[str, Any] = {"method": name, "probability": p}
            for key, label in (
                ("semi_major", "semi-major [m]"),
                ("semi_minor", "semi-minor [m]"),
                ("angle_deg", "angle [deg]"),
            ):
                row[label] = float(est[key])
                row[f"{label} 95 % lower"] = float(at[key].sel(bound="lower"))
                row[f"{label} 95 % upper"] = float(at[key].sel(bound="upper"))
            rows.append(row)
    if not rows:
        return None, "No Monte Carlo or Latin hypercube method: no sampling uncertainty to show."
    return pd.DataFrame(rows), (
        "Final ellipses of the sampling methods with 95 % percentile-bootstrap intervals (1000 resamples "
        "of the runs, seeded). For a near-circular ellipse the sample semi-major axis is biased up and "
        "the semi-minor down, more than these intervals show."
    )


def measured_path(study: Study) -> pd.DataFrame | None:
    """The measured trajectory CSV (columns x, y, optional time), or None if not given or gone."""
    path = study.analysis.measured_path
    if path is None or not path.is_file():
        return None
    from uqmob.errors import UserInputError
    from uqmob.study.loader import read_measured_path

    try:
        return read_measured_path(path)  # type: ignore[no-any-return]
    except UserInputError as exc:
        raise UserInputError(f"[analysis].measured_path = {str(path)!r}: {exc}") from exc


def inside_ellipses(points: np.ndarray, ellipses: xr.Dataset) -> np.ndarray:
    """True where ``points[i]`` lies inside ellipse ``i`` (all arrays aligned along the first axis).

    Examples
    --------
    >>> e = xr.Dataset({"center_x": ("n", [0.0, 0.0]), "center_y": ("n", [0.0, 0.0]),
    ...                 "semi_major": ("n", [2.0, 2.0]), "semi_minor": ("n", [1.0, 1.0]),
    ...                 "angle_deg": ("n", [0.0, 90.0])})
    >>> inside_ellipses(np.array([[1.5, 0.0], [1.5, 0.0]]), e).tolist()
    [True, False]
    """
    dx = points[:, 0] - ellipses.center_x.values
    dy = points[:, 1] - ellipses.center_y.values
    angle = np.radians(ellipses.angle_deg.values)
    u = dx * np.cos(angle) + dy * np.sin(angle)
    v = -dx * np.sin(angle) + dy * np.cos(angle)
    return (
        _scaled_squared(u, ellipses.semi_major.values) + _scaled_squared(v, ellipses.semi_minor.values)
    ) <= 1.0


def _scaled_squared(offset: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``(offset / axis)^2``; a zero-width axis (a deterministic output) holds only offset 0."""
    safe = np.where(axis > 0, axis, 1.0)
    return np.where(axis > 0, (offset / safe) ** 2, np.where(offset == 0, 0.0, np.inf))


def _matching_steps(measured: pd.DataFrame, ellipses: xr.Dataset) -> np.ndarray:
    """For each measured point, the time step of the prediction it is compared with."""
    if TIME not in ellipses.dims:
        return np.zeros(len(measured), dtype=int)
    if "time" in measured.columns:
        times = ellipses[TIME].values
        return np.abs(times[None, :] - measured["time"].to_numpy()[:, None]).argmin(axis=1)
    centre = np.stack(
        [ellipses.isel(probability=0).center_x.values, ellipses.isel(probability=0).center_y.values]
    )
    points = measured[["x", "y"]].to_numpy()
    d2 = ((points[:, :, None] - centre[None, :, :]) ** 2).sum(axis=1)
    return d2.argmin(axis=1)


def measured_coverage_table(study_run: Any) -> Table:
    """Fraction of the measured path's points inside each method's ellipses."""
    study = study_run.study
    if study.analysis.measured_path is None:
        return None, "No measured trajectory in the study ([analysis].measured_path)."
    measured = measured_path(study)
    if measured is None:
        return None, f"The measured trajectory {study.analysis.measured_path} is not there any more."
    if not has_position(study_run):
        return None, "Measured-path coverage omitted: the reported outputs lack x and y."
    rows = []
    matching = (
        "the prediction at the nearest time"
        if "time" in measured.columns
        else "the nearest point of the mean path"
    )
    for name, run in study_run.methods.items():
        ellipses = position_ellipses(run.result, study.analysis.ellipse_probabilities)
        steps = _matching_steps(measured, ellipses)
        row: dict[str, Any] = {"method": name, "points": len(measured)}
        for p in study.analysis.ellipse_probabilities:
            e = ellipses.sel(probability=p)
            if TIME in e.dims:
                e = e.isel({TIME: xr.DataArray(steps, dims="n")})
            else:
                e = e.expand_dims(n=len(steps))
            inside = inside_ellipses(measured[["x", "y"]].to_numpy(), e.transpose("n", ...))
            row[f"inside {p:g} ellipse"] = float(inside.mean())
        rows.append(row)
    return pd.DataFrame(rows), f"Each measured point is compared with {matching}."


def sobol_table(study_run: Any) -> Table:
    """First and total Sobol indices of every reported output at the last time step (PCE methods)."""
    rows = []
    for name, run in study_run.methods.items():
        try:
            first, total = run.result.sobol_first(), run.result.sobol_total()
            loo = run.result.loo_error()
        except UnsupportedQuery:
            continue
        for output in first.data_vars:
            f, t = _final(first[output]), _final(total[output])
            wheel = chosen_wheel(study_run.study, f)
            if wheel is not None:
                f, t = f.sel({WHEEL: wheel}), t.sel({WHEEL: wheel})
            if set(f.dims) != {PARAMETER}:
                continue
            label = f"{output}[{wheel}]" if wheel else str(output)
            error = float(_final(loo[output], wheel))
            for parameter in f[PARAMETER].values:
                rows.append(
                    {
                        "method": name,
                        "output": label,
                        "parameter": str(parameter),
                        "first": float(f.sel({PARAMETER: parameter})),
                        "total": float(t.sel({PARAMETER: parameter})),
                        "LOO error of the PCE": error,
                    }
                )
    if not rows:
        return None, "Sobol indices omitted: no PCE method in the study."
    return pd.DataFrame(rows), (
        f"{at_the_end(study_run)}; NaN for an output that does not vary. Indices of a PCE whose LOO error "
        f"exceeds {LOO_LIMIT:g} are unreliable."
    )


def failures_table(study_run: Any) -> Table:
    """How many runs failed, and why, per method."""
    rows = []
    for name, run in study_run.methods.items():
        status = pd.Series(np.asarray(run.runs["status"].values, dtype=str))
        for reason, count in status[status != "ok"].value_counts().items():
            rows.append({"method": name, "reason": reason, "runs": int(count)})
    if not rows:
        return None, "Every run succeeded."
    return pd.DataFrame(rows), "Failed runs are left out of the statistics."


#: A PCE whose relative leave-one-out error exceeds this misses over 10 % of the output's variance.
LOO_LIMIT = 0.1


def _labelled(da: xr.DataArray) -> list[tuple[str, str | None, xr.DataArray]]:
    """``(label, wheel, values)`` for the output itself, or for each of its wheels."""
    if WHEEL not in da.dims:
        return [("", None, da)]
    return [(f"[{w}]", str(w), da.sel({WHEEL: w})) for w in da[WHEEL].values]


def _worst(da: xr.DataArray) -> float:
    """The largest finite value of ``da`` (NaN marks a step where the output does not vary)."""
    values = np.asarray(da.values, dtype=float)
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else math.nan


def surrogate_quality(study_run: Any) -> pd.DataFrame | None:
    """Leave-one-out error of every PCE method and output, with the fitted degree and terms.

    ``LOO error`` is the value ``summary.json`` holds (:meth:`uqmob.results.Result.loo_error`
    at the last time step, relative to the output's variance); ``worst LOO error`` is the
    largest over the time steps.
    """
    rows = []
    for name, run in study_run.methods.items():
        try:
            loo = ask(run.result, "loo_error")
            kept, degree = ask(run.result, "kept_terms"), ask(run.result, "degree")
        except UnsupportedQuery:
            continue
        candidates = int(kept.attrs.get("n_candidates", kept.sizes.get("term", 0)))
        for output in loo.data_vars:
            n_kept = kept[output].sum("term")
            for label, wheel, values in _labelled(loo[output]):
                last = _final(values)
                if last.ndim:  # other dims: not tabulated
                    continue
                terms = _final(n_kept, wheel)
                rows.append(
                    {
                        "method": name,
                        "output": f"{output}{label}",
                        "LOO error": float(last),
                        "worst LOO error": _worst(values),
                        "degree": int(degree[output]),
                        "terms kept": int(terms) if terms.ndim == 0 else int(terms.max()),
                        "candidate terms": candidates,
                        "successful runs": run.n_runs - run.failed_runs,
                    }
                )
    return pd.DataFrame(rows) if rows else None


def surrogate_quality_table(study_run: Any) -> Table:
    """:func:`surrogate_quality` as a report table, or a note when no method is a PCE."""
    df = surrogate_quality(study_run)
    if df is None:
        return None, "No PCE method in the study: no surrogate to judge."
    same = (df["LOO error"] == df["worst LOO error"]) | df["worst LOO error"].isna()
    if same.all():
        df = df.drop(columns="worst LOO error")
    note = (
        "Relative leave-one-out (LOO) error of each PCE: the mean squared error in predicting each run "
        "from a fit without it, divided by the output's variance, at the last time step"
        + ("; worst LOO error is the largest over time" if "worst LOO error" in df.columns else "")
        + f". Below {LOO_LIMIT:g} the surrogate is trustworthy; above 1 it predicts worse than the mean. "
        "NaN: the output does not vary."
    )
    return df, note


def surrogate_warnings(study_run: Any) -> list[str]:
    """One warning line per PCE method with an output whose LOO error exceeds :data:`LOO_LIMIT`.

    Judged at the last time step, where the tables and ``summary.json`` report the statistics:
    earlier, where an output hardly varies (at the start of a traverse, say), the error relative
    to its tiny variance can spike without saying anything about the statistics reported.
    """
    df = surrogate_quality(study_run)
    if df is None:
        return []
    lines = []
    last = df["LOO error"].fillna(-np.inf)
    for name, rows in df[last > LOO_LIMIT].groupby("method", sort=False):
        errors = ", ".join(
            f"{output} {value:.3g}" for output, value in zip(rows["output"], rows["LOO error"], strict=True)
        )
        largest = float(rows["LOO error"].max())
        meaning = (
            "above 1: it predicts left-out runs worse than the output's mean does"
            if largest > 1
            else f"above {LOO_LIMIT:g}: it misses over {LOO_LIMIT:.0%} of their variance on left-out runs"
        )
        run = study_run.methods[name]
        lines.append(
            f"**Warning:** the PCE `{name}` (degree {int(rows['degree'].max())}, "
            f"{run.n_runs - run.failed_runs} runs) fits poorly — LOO error at the last time step {errors} "
            f"({meaning}). "
            "The statistics and Sobol indices of these outputs are unreliable; raise the order or the runs."
        )
    return lines
