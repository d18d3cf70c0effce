"""Hazard probabilities from a fitted method: the one entry point, :func:`estimate_hazards`.

- Monte Carlo and Latin hypercube results: the fraction of runs in which each hazard happened, by
  each time and at the end, with the exact (Clopper-Pearson) 95 % interval.
- PCE results: the surrogate of the whole path sampled at ``surrogate_samples`` scrambled-Sobol
  inputs (:func:`sample_surrogate`), then the **surrogate check** (:func:`surrogate_check`): the
  true model rerun, through the ``simulate`` callable the caller passes, at the samples whose
  surrogate paths come closest to each hazard's boundary, their verdicts replacing the
  surrogate's (the hybrid estimator of Li & Xiu, J. Comput. Phys. 229, 2010); subset simulation
  on the surrogate when the probability is small, FORM when asked.
- Every method with ``x`` and ``y``: the ellipse-based (Gaussian position) estimate next to these.

``simulate(inputs) -> outputs`` takes a design Dataset (dim ``sample``, one variable per
parameter in physical units) and returns the backend's outputs with ``status``: the runner passes
one that runs the study's backend, a test passes any model. This package never imports the runner.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from scipy.stats import qmc

from uqmob.contract import SAMPLE, STATUS, TIME, ok_mask
from uqmob.errors import SimulationError
from uqmob.hazards.ellipse import ellipse_probabilities
from uqmob.hazards.evaluate import judge, outputs_needed, passage_counts, path_arrays
from uqmob.hazards.form import form
from uqmob.hazards.intervals import clopper_pearson
from uqmob.hazards.kinds import Failed, Hazard
from uqmob.hazards.paths import PathSurrogate, physical_point, standard_from_normal
from uqmob.hazards.report import Estimate, HazardReport
from uqmob.hazards.spec import ANY, HazardSpec
from uqmob.hazards.subset import subset_simulation

Simulate = Callable[[xr.Dataset], xr.Dataset]

#: Default number of surrogate paths sampled (rounded up to a power of two, for Sobol points).
SURROGATE_SAMPLES = 2**18
#: Below this surrogate probability, ``rare_event = "auto"`` runs subset simulation.
RARE = 1e-3


def estimate_hazards(
    specs: Sequence[HazardSpec],
    result: Any,
    runs: xr.Dataset,
    *,
    simulate: Simulate | None = None,
    surrogate_samples: int = SURROGATE_SAMPLES,
    seed: int = 0,
    subset_samples: int = 2000,
) -> HazardReport:
    """Every hazard's probability for one fitted method.

    Parameters
    ----------
    specs
        The study's hazards (:func:`uqmob.hazards.spec.parse_hazards`).
    result
        The method's :class:`uqmob.results.Result`.
    runs
        The method's runs: every output, ``status`` included (failed runs too).
    simulate
        Runs the true model at new inputs, for a PCE's surrogate check; None skips the check.
    surrogate_samples
        Surrogate paths a PCE samples (a power of two at least this many).
    seed
        Seed of the surrogate samples, subset simulation's chains and the Gaussian points.
    subset_samples
        Samples per level of subset simulation.
    """
    hazards = [s.hazard for s in specs]
    names = outputs_needed(hazards)
    if getattr(result, "kind", "") == "pce":
        report = _pce(specs, result, runs, simulate, surrogate_samples, seed, subset_samples)
    else:
        kind = getattr(result, "kind", "")
        # other designs (Saltelli's, a kriging's space-filling one) follow the input distribution
        # only run by run: the fraction is fair, its binomial interval assumes independence
        independent = kind in ("monte-carlo", "latin-hypercube")
        estimator = "fraction of runs" if independent else "fraction of design runs"
        report = _sampled(hazards, runs, names, estimator)
    if all(n in result.output_names for n in names):
        report.ellipse = ellipse_probabilities([h for h in hazards if h.uses_outputs], result, report.time)
        for name, series in report.ellipse.items():
            sampled = report.best(name)
            # where the Gaussian reading and the sampled paths disagree: largest gap over time
            gap = None if sampled.over_time is None else float(np.max(np.abs(series - sampled.over_time)))
            details = {"sampled": sampled.probability, "largest_gap_over_time": gap}
            report.add(name, Estimate("ellipse", float(np.max(series)), 0, 0, details=details))
        if report.ellipse:
            report.ellipse[ANY] = np.max(np.stack(list(report.ellipse.values())), axis=0)
    return report


# -- Monte Carlo and Latin hypercube -----------------------------------------------------------------
def _ok_runs(runs: xr.Dataset, names: Sequence[str]) -> np.ndarray:
    keep = [n for n in names if n in runs] + ([STATUS] if STATUS in runs else [])
    return np.asarray(ok_mask(runs[keep]).values, dtype=bool)


def _fraction_estimate(
    estimator: str, passage: np.ndarray, n_total: int, model_runs: int, surrogate_evaluations: int = 0
) -> Estimate:
    """The fraction estimate of a first-passage indicator ``(sample, time)`` over ``n_total``."""
    counts = passage.sum(axis=0)
    interval = clopper_pearson(counts, n_total)
    return Estimate(
        estimator,
        float(counts[-1] / n_total),
        model_runs,
        surrogate_evaluations,
        interval_95=(float(interval[-1, 0]), float(interval[-1, 1])),
        over_time=counts / n_total,
        interval_over_time=interval,
        details={"events": int(counts[-1]), "samples": int(n_total)},
    )


def _sampled(
    hazards: Sequence[Hazard], runs: xr.Dataset, names: Sequence[str], estimator: str = "fraction of runs"
) -> HazardReport:
    n_runs = int(runs.sizes[SAMPLE])
    ok = _ok_runs(runs, names)
    status_failed = (
        np.asarray(runs[STATUS].values != "ok", dtype=bool)
        if STATUS in runs
        else np.zeros(n_runs, dtype=bool)
    )
    good = runs.isel({SAMPLE: np.flatnonzero(ok)})
    values, time = path_arrays(good, names)
    report = HazardReport(time)
    verdicts = judge(hazards, values, time)
    for hazard in hazards:
        if hazard.uses_outputs:
            report.add(
                hazard.name,
                _fraction_estimate(estimator, verdicts.passage[hazard.name], int(ok.sum()), n_runs),
            )
        else:
            # known per run only: the series over time is the end value at every step
            passage = np.repeat((~ok | status_failed)[:, None], len(time), axis=1)
            report.add(hazard.name, _fraction_estimate(estimator, passage, n_runs, n_runs))
    any_ok = verdicts.any_passage()
    if any(isinstance(h, Failed) for h in hazards):
        # a failed run counts as a hazard; an ok run when any output hazard happened
        passage = np.repeat((~ok)[:, None], len(time), axis=1)
        if any_ok is not None:
            passage[ok] |= any_ok
        report.add(ANY, _fraction_estimate(estimator, passage, n_runs, n_runs))
    elif any_ok is not None:
        report.add(ANY, _fraction_estimate(estimator, any_ok, int(ok.sum()), n_runs))
    return report


# -- PCE -----------------------------------------------------------------------------------------------
@dataclass
class SurrogateSample:
    """Surrogate paths judged at ``xi``: counts over time and every sample's margin per hazard."""

    xi: np.ndarray
    time: np.ndarray
    counts: dict[str, np.ndarray]
    margin: dict[str, np.ndarray]

    @property
    def n(self) -> int:
        return int(self.xi.shape[1])


def sobol_standard_points(space: Any, n: int, seed: int) -> np.ndarray:
    """``2^ceil(log2 n)`` scrambled-Sobol points mapped to the space's standard variables."""
    log2 = max(1, int(np.ceil(np.log2(max(n, 2)))))
    u = qmc.Sobol(space.dimension, scramble=True, seed=seed).random_base2(log2)
    return np.asarray(space.from_unit_cube(u.T), dtype=float)


def sample_surrogate(
    hazards: Sequence[Hazard], surrogate: PathSurrogate, n: int, seed: int = 0
) -> SurrogateSample:
    """Judge ``n`` (rounded up to a power of two) surrogate paths, chunk by chunk.

    Scrambled Sobol points rather than random ones: the fraction of points beyond a smooth
    boundary converges about as ``1/n`` instead of ``1/sqrt(n)``, so the reported Clopper-Pearson
    interval (which assumes independent samples) is conservative.
    """
    hazards = [h for h in hazards if h.uses_outputs]
    xi = sobol_standard_points(surrogate.space, n, seed)
    n = xi.shape[1]
    time = surrogate.time
    counts = {h.name: np.zeros(len(time), dtype=np.int64) for h in hazards}
    counts[ANY] = np.zeros(len(time), dtype=np.int64)
    margin = {h.name: np.empty(n) for h in hazards}
    for sl, values in surrogate.chunks(xi):
        verdicts = judge(hazards, values, time)
        for name, first in verdicts.first.items():
            counts[name] += passage_counts(first, len(time))
            margin[name][sl] = verdicts.margin[name]
        any_first = verdicts.any_first()
        if any_first is not None:
            counts[ANY] += passage_counts(any_first, len(time))
    return SurrogateSample(xi, time, counts, margin)


@dataclass
class CheckOutcome:
    """The surrogate check: corrected counts over time and what the reruns showed, per hazard."""

    counts: dict[str, np.ndarray]
    reruns: int
    failed_reruns: int
    details: dict[str, dict[str, Any]]


#: Rounds of the surrogate check: each doubles the reruns of a hazard whose band is too narrow.
CHECK_ROUNDS = 4


def surrogate_check(
    specs: Sequence[HazardSpec],
    sample: SurrogateSample,
    surrogate: PathSurrogate,
    simulate: Simulate,
    rounds: int = CHECK_ROUNDS,
) -> CheckOutcome | None:
    """Rerun the true model at the samples nearest each hazard's boundary; correct the counts.

    For each hazard the ``check_runs`` samples with the smallest ``|margin|`` are chosen and the
    union is simulated; every hazard's verdict on every rerun sample (and "any") is then taken from
    the true path instead of the surrogate's. A rerun the backend marks failed keeps the
    surrogate's verdict and is counted in ``failed_reruns``.

    Li & Xiu's hybrid estimator is exact when every sample whose surrogate margin is within the
    surrogate's error of the boundary is rerun. So per hazard the check compares the band it
    reran (``band``: the largest ``|margin|`` among its chosen samples) with the largest error it
    saw there (``max_error``: ``|margin_true - margin_surrogate|``); while the error is not below
    the band, the hazard's reruns are doubled (at most ``rounds - 1`` times, only new samples are
    run). ``band_covers_error`` says whether that was reached; ``changed_sides`` counts the
    reruns whose verdict at the end differs from the surrogate's.
    """
    hazards = [s.hazard for s in specs if s.hazard.uses_outputs]
    budget = {
        s.hazard.name: min(s.check_runs, sample.n)
        for s in specs
        if s.check_runs > 0 and s.hazard.name in sample.margin
    }
    if not budget:
        return None
    names = outputs_needed(hazards)
    n_time = len(sample.time)
    order = {name: np.argsort(np.abs(sample.margin[name]), kind="stable") for name in budget}
    done = np.zeros(0, dtype=np.int64)
    done_ok = np.zeros(0, dtype=bool)
    true_first = {h.name: np.zeros(0, dtype=np.int64) for h in hazards}
    true_margin = {h.name: np.zeros(0) for h in hazards}
    covered: dict[str, bool] = {}
    chosen: dict[str, np.ndarray] = {}
    for round_ in range(max(1, rounds)):
        chosen = {name: order[name][:k] for name, k in budget.items()}
        new = np.setdiff1d(np.unique(np.concatenate(list(chosen.values()))), done)
        if new.size:
            ok, first, margin = _rerun(hazards, names, sample, surrogate, simulate, new)
            done, done_ok = np.concatenate([done, new]), np.concatenate([done_ok, ok])
            for name in true_first:
                true_first[name] = np.concatenate([true_first[name], first[name]])
                true_margin[name] = np.concatenate([true_margin[name], margin[name]])
        surrogate_margin = {name: sample.margin[name][done] for name in true_margin}
        for name in budget:
            mine = np.isin(done, chosen[name]) & done_ok
            error = np.abs(true_margin[name][mine] - surrogate_margin[name][mine])
            band = float(np.max(np.abs(sample.margin[name][chosen[name]])))
            covered[name] = bool(error.size) and float(error.max()) < band
        if all(covered.values()) or round_ == rounds - 1:
            break
        budget = {name: k if covered[name] else min(2 * k, sample.n) for name, k in budget.items()}
    good = done[done_ok]
    surrogate_verdicts = judge(hazards, surrogate.evaluate(sample.xi[:, good]), sample.time)
    true_ok = {name: f[done_ok] for name, f in true_first.items()}
    counts = {name: c.copy() for name, c in sample.counts.items()}
    details: dict[str, dict[str, Any]] = {}
    for name in counts:
        if name == ANY:
            s_first, t_first = surrogate_verdicts.any_first(), np.minimum.reduce(list(true_ok.values()))
        else:
            s_first, t_first = surrogate_verdicts.first[name], true_ok[name]
        if s_first is None:
            continue
        counts[name] += passage_counts(t_first, n_time) - passage_counts(s_first, n_time)
        flipped = (s_first < n_time) != (t_first < n_time)
        entry: dict[str, Any] = {"reruns": int(good.size), "changed_sides": int(np.count_nonzero(flipped))}
        if name in chosen:
            mine = np.isin(good, chosen[name])
            error = np.abs(true_margin[name][done_ok] - surrogate_verdicts.margin[name])[mine]
            error = error[np.isfinite(error)]
            entry.update(
                reruns=int(mine.sum()),
                changed_sides=int(np.count_nonzero(flipped[mine])),
                band=float(np.max(np.abs(sample.margin[name][chosen[name]]))),
                max_error=float(error.max()) if error.size else None,
                band_covers_error=covered[name],
            )
        details[name] = entry
    return CheckOutcome(counts, int(done.size), int((~done_ok).sum()), details)


def _rerun(
    hazards: Sequence[Hazard],
    names: Sequence[str],
    sample: SurrogateSample,
    surrogate: PathSurrogate,
    simulate: Simulate,
    index: np.ndarray,
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The true model at the surrogate samples ``index``: which ran, and each hazard's verdict
    (``n_time`` and NaN where a run failed)."""
    inputs = surrogate.space.to_dataset(sample.xi[:, index])
    outputs = simulate(inputs)
    if SAMPLE in outputs.coords and SAMPLE in inputs.coords:
        outputs = outputs.sel({SAMPLE: inputs[SAMPLE].values})
    ok = _ok_runs(outputs, names)
    n_time = len(sample.time)
    first = {h.name: np.full(index.size, n_time, dtype=np.int64) for h in hazards}
    margin = {h.name: np.full(index.size, np.nan) for h in hazards}
    if ok.any():
        values, time = path_arrays(outputs.isel({SAMPLE: np.flatnonzero(ok)}), names)
        if len(time) != n_time or not np.allclose(time, sample.time):
            raise SimulationError(
                f"surrogate check: the reruns' time grid ({len(time)} steps) differs from the fitted "
                f"runs' ({n_time} steps)"
            )
        verdicts = judge(hazards, values, time)
        for name in first:
            first[name][ok] = verdicts.first[name]
            margin[name][ok] = verdicts.margin[name]
    return ok, first, margin


def _limit_state_u(hazard: Hazard, surrogate: PathSurrogate) -> Callable[[np.ndarray], np.ndarray]:
    """``G(u)``: the hazard's margin on the surrogate path at standard normal ``u``."""

    def g(u: np.ndarray) -> np.ndarray:
        xi = standard_from_normal(surrogate.space, u)
        return judge([hazard], surrogate.evaluate(xi), surrogate.time).margin[hazard.name]

    return g


def _pce(
    specs: Sequence[HazardSpec],
    result: Any,
    runs: xr.Dataset,
    simulate: Simulate | None,
    n_samples: int,
    seed: int,
    subset_samples: int,
) -> HazardReport:
    hazards = [s.hazard for s in specs]
    names = outputs_needed(hazards)
    n_design = int(runs.sizes[SAMPLE])
    design_ok = _ok_runs(runs, names)
    fail_fraction = float(1 - design_ok.mean()) if n_design else 0.0
    if not names:  # only "failed" hazards: the design runs are all there is
        report = HazardReport(
            np.asarray(runs[TIME].values, dtype=float) if TIME in runs.coords else np.zeros(1)
        )
        _design_failures(report, specs, design_ok, n_design)
        return report
    surrogate = PathSurrogate(result, names)
    sample = sample_surrogate(hazards, surrogate, n_samples, seed)
    n = sample.n
    report = HazardReport(sample.time)
    for name, counts in sample.counts.items():
        if name == ANY and not any(h.uses_outputs for h in hazards):
            continue
        report.add(name, _count_estimate("surrogate", counts, n, n_design, n))
    check = surrogate_check(specs, sample, surrogate, simulate) if simulate is not None else None
    if check is not None:
        for name, counts in check.counts.items():
            if name not in check.details:
                continue
            estimate = _count_estimate("surrogate-check", counts, n, n_design + check.reruns, n)
            estimate.details.update(check.details[name], failed_reruns=check.failed_reruns)
            report.add(name, estimate, choose=True)
    for spec in specs:
        hazard = spec.hazard
        if not hazard.uses_outputs:
            continue
        p_sampled = report.best(hazard.name).probability
        wanted = spec.rare_event
        run_subset = wanted in ("subset-simulation", "both") or (wanted == "auto" and p_sampled < RARE)
        run_form = wanted in ("form", "both")
        g = _limit_state_u(hazard, surrogate)
        if run_subset:
            ss = subset_simulation(g, surrogate.space.dimension, n_per_level=subset_samples, seed=seed)
            estimate = Estimate(
                "subset-simulation",
                ss.probability,
                n_design,
                ss.evaluations,
                cov=ss.cov,
                details={
                    "levels": len(ss.thresholds),
                    "converged": ss.converged,
                    **({} if ss.converged else {"below": float(0.1 ** len(ss.thresholds))}),
                },
            )
            # one that ran out of levels is a bound, not an estimate: it never replaces the sampled one
            report.add(hazard.name, estimate, choose=p_sampled < RARE and ss.converged)
        if run_form:
            report.add(hazard.name, _form_estimate(hazard, g, sample, surrogate, n_design))
    if any(isinstance(h, Failed) for h in hazards):
        _design_failures(report, specs, design_ok, n_design, fail_fraction)
    return report


def _count_estimate(
    estimator: str, counts: np.ndarray, n: int, model_runs: int, evaluations: int
) -> Estimate:
    interval = clopper_pearson(counts, n)
    return Estimate(
        estimator,
        float(counts[-1] / n),
        model_runs,
        evaluations,
        interval_95=(float(interval[-1, 0]), float(interval[-1, 1])),
        over_time=counts / n,
        interval_over_time=interval,
        details={"events": int(counts[-1]), "samples": int(n)},
    )


def _form_estimate(
    hazard: Hazard,
    g: Callable[[np.ndarray], np.ndarray],
    sample: SurrogateSample,
    surrogate: PathSurrogate,
    n_design: int,
) -> Estimate:
    # start from the failing surrogate sample nearest the origin in u (else the closest to failing)
    from scipy import special

    unit = np.column_stack(
        [p.standard.fwd(row) for p, row in zip(surrogate.space.parameters, sample.xi, strict=True)]
    ).T
    u = special.ndtri(np.clip(unit, 1e-16, 1 - 1e-16))
    margin = sample.margin[hazard.name]
    failing = np.flatnonzero(margin > 0)
    if failing.size:
        start = u[:, failing[np.argmin((u[:, failing] ** 2).sum(axis=0))]]
    else:
        start = u[:, int(np.argmax(margin))]
    result = form(g, start)
    return Estimate(
        "form",
        result.probability,
        n_design,
        result.evaluations,
        details={
            "beta": result.beta,
            "design_point": physical_point(surrogate.space, result.design_point),
            "converged": result.converged,
        },
    )


def _design_failures(
    report: HazardReport,
    specs: Sequence[HazardSpec],
    ok: np.ndarray,
    n_design: int,
    fraction: float | None = None,
) -> None:
    """The ``failed`` hazards of a PCE: the failed fraction of its design runs; and "any" with it."""
    n_failed = int((~ok).sum())
    interval = clopper_pearson(n_failed, n_design)
    p_fail = n_failed / n_design if n_design else float("nan")
    for spec in specs:
        if isinstance(spec.hazard, Failed):
            report.add(
                spec.hazard.name,
                Estimate(
                    "design runs",
                    p_fail,
                    n_design,
                    0,
                    interval_95=(float(interval[0]), float(interval[1])),
                    details={"events": n_failed, "samples": n_design},
                ),
            )
    if ANY in report.estimates and n_failed:
        # P(any) = P(failed) + P(ok) P(any output hazard), the surrogate standing for the runs that
        # succeed; the interval is the sampled one's, so it leaves out the failed fraction's own error
        best = report.best(ANY)

        def combine(p: Any) -> Any:
            return p_fail + (1 - p_fail) * p

        low_high = best.interval_95
        combined_interval = None if low_high is None else (combine(low_high[0]), combine(low_high[1]))
        combined = Estimate(
            best.estimator + " and design-run failures",
            combine(best.probability),
            best.model_runs,
            best.surrogate_evaluations,
            interval_95=combined_interval,
            over_time=None if best.over_time is None else combine(best.over_time),
            interval_over_time=None if best.interval_over_time is None else combine(best.interval_over_time),
            details={"failed_fraction": p_fail},
        )
        report.add(ANY, combined, choose=True)
