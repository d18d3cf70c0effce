"""Sparse PCE against plain least squares, chaospy and OpenTURNS (area "sparse_pce").

Three functions with analytic moments and Sobol indices (:mod:`uqmob_analytic.functions`), on the
same Latin hypercube designs (3 designs per budget, 50/100/200/400 runs):

- Ishigami (3 inputs, uniform on [-pi, pi]);
- Sobol' g function (8 inputs, uniform on [0, 1], a = 0, 1, 4.5, 9, 99, 99, 99, 99);
- ``exp(sum a_i xi_i)`` with 5 standard normal inputs, a = 0.5, 0.4, 0.3, 0.2, 0.1 (lognormal).

Contenders:

- uqmob sparse with automatic degree: ``fit = "lars"`` and ``"omp"``, degrees 1, 2, ... up to
  ``max_degree`` (14, 5, 6), stopped by :class:`uqmob.pce.adaptive.DegreeSearch` (3 degrees
  without a better corrected LOO); nothing tuned per function;
- uqmob LARS at a fixed degree (the oracle degree below);
- uqmob OLS and chaospy OLS (``chaospy.fit_regression``): the paper's rule, the largest total
  degree whose term count is at most half the runs;
- OpenTURNS ``FunctionalChaosAlgorithm`` with ``LeastSquaresMetaModelSelectionFactory(LARS(),
  CorrectedLeaveOneOut())`` on a total-degree candidate basis, fitted at every degree
  1..``max_degree``. OpenTURNS has no degree search driven by the LOO error, so it is given
  uqmob's: the same degrees in the same order and the same stopping rule, on OpenTURNS' own
  corrected LOO error ("openturns lars search"); its time is the sum of the fits at every degree
  the search had to try. It is also shown at the *oracle degree*: the degree whose median Sobol
  error over the 3 designs is smallest *against the analytic answer*, which no user can know.

Targets, each like for like:

1. uqmob LARS at the oracle degree against OpenTURNS at the same degree (the same candidates):
   Sobol error no worse (within 0.1 %), fit time at most 2x.
2. uqmob LARS with automatic degree against OpenTURNS' search: Sobol error no worse (within
   0.1 %), time at most 2x OpenTURNS' whole search.

The oracle rows, OMP and the OLS contenders carry no target (information).

The error is the largest absolute error over all first and total Sobol indices, and the absolute
errors of mean and standard deviation relative to the true standard deviation; each is the median
over the 3 designs. A fit's time is its best of :data:`REPEAT` calls (the least disturbed by the
shared machine), median over the designs; it covers building and evaluating the candidate basis
and the fit, not the statistics computed afterwards, nor the input distribution each code is
given once. Linear algebra runs single-threaded (``OPENBLAS_NUM_THREADS=1``) for every contender:
on this shared 2-core machine multi-threaded BLAS makes small factorisations 100x slower.

A second part times the time-series fit as ``PCEMethod.analyze`` does it
(:func:`uqmob.pce.selection.fit_expansion`, one shared basis per output variable): 200 runs x 10
outputs x 600 steps against one time step's sparse fit of the same 10 outputs (each its own LARS
path; target: less than 5x). A single column's fit and one basis for all 6000 columns are shown
too.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import chaospy as cp
import numpy as np
from scipy.stats import qmc

sys.path.insert(0, str(Path(__file__).parent))
from _common import best_time, row, write_results

from uqmob.parameters import ParameterSpace
from uqmob.pce.adaptive import DegreeSearch, choose_degree, score
from uqmob.pce.basis import Basis, number_of_terms
from uqmob.pce.fit import fit_ols
from uqmob.pce.selection import fit_expansion
from uqmob.pce.sparse import fit_lars, fit_omp
from uqmob.pce.statistics import sobol_indices
from uqmob_analytic import functions

BUDGETS = (50, 100, 200, 400)
#: Errors within this relative distance count as equal (the same model up to round-off).
TIE_RTOL = 1e-3
#: Fit time targets: at most this many times OpenTURNS'.
TIME_RATIO = 2.0
DESIGNS = 3
#: Each timed fit is repeated this many times and its best time kept, for every contender alike.
REPEAT = 2

T = TypeVar("T")


@dataclass(frozen=True)
class Case:
    name: str
    space: ParameterSpace
    model: Callable[[np.ndarray], np.ndarray]  # physical points (d, n) -> (n,)
    exact: functions.ExactStatistics
    max_degree: int  # both degree searches try 1..max_degree; OpenTURNS is fitted at each


def cases() -> list[Case]:
    a_g = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0]
    a_e = [0.5, 0.4, 0.3, 0.2, 0.1]
    return [
        Case(
            "ishigami",
            ParameterSpace.from_mapping(functions.ishigami_inputs()),
            functions.ishigami,
            functions.ishigami_statistics(),
            14,
        ),
        Case(
            "g-function-8",
            ParameterSpace.from_mapping(functions.g_function_inputs(8)),
            lambda x: functions.g_function(x, a_g),
            functions.g_function_statistics(a_g),
            5,
        ),
        Case(
            "exp-normal-5",
            ParameterSpace.from_mapping(functions.exp_linear_inputs(5)),
            lambda x: functions.exp_linear(x, a_e),
            functions.exp_linear_statistics(a_e),
            6,
        ),
    ]


@dataclass(frozen=True)
class Outcome:
    """One contender on one design."""

    errors: np.ndarray  # [Sobol error, mean error / std, std error / std]
    seconds: float
    degree: int | None = None  # the degree used, or chosen by a search
    fitted: int | None = None  # degrees a search fitted


def timed(fn: Callable[[], T]) -> tuple[T, float]:
    """``fn()`` and its best wall time over :data:`REPEAT` calls."""
    best = np.inf
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


# -- statistics of one expansion -------------------------------------------------------------------
def errors(case: Case, mean: float, std: float, first: np.ndarray, total: np.ndarray) -> np.ndarray:
    """[Sobol error, mean error / std, std error / std]."""
    exact = case.exact
    sobol = max(np.abs(first - exact.first).max(), np.abs(total - exact.total).max())
    return np.array([sobol, abs(mean - exact.mean) / exact.std, abs(std - exact.std) / exact.std])


def from_coefficients(case: Case, basis: Basis, c: np.ndarray) -> np.ndarray:
    no = np.array([False])
    first = sobol_indices(c, basis.first_order_mask(), no)[:, 0]
    total = sobol_indices(c, basis.total_order_mask(), no)[:, 0]
    return errors(case, float(c[0, 0]), float(np.sqrt((c[1:, 0] ** 2).sum())), first, total)


def paper_degree(dimension: int, n: int) -> int:
    degree = 1
    while number_of_terms(dimension, degree + 1) * 2 <= n:
        degree += 1
    return degree


# -- contenders ------------------------------------------------------------------------------------
def uqmob_search(case: Case, xi: np.ndarray, y: np.ndarray, fit: Callable) -> Outcome:
    def run() -> Any:
        basis = Basis(case.space, case.max_degree)
        return basis, choose_degree(basis.evaluate(xi), basis.multi_indices, y[:, None], fit)

    (basis, choice), seconds = timed(run)
    return Outcome(
        from_coefficients(case, basis, choice.fit.coefficients), seconds, choice.degree, len(choice.degrees)
    )


def uqmob_lars_at(case: Case, xi: np.ndarray, y: np.ndarray, degree: int) -> Outcome:
    def run() -> Any:
        basis = Basis(case.space, degree)
        return basis, fit_lars(basis.evaluate(xi), y[:, None])

    (basis, fit), seconds = timed(run)
    return Outcome(from_coefficients(case, basis, fit.coefficients), seconds, degree)


def uqmob_ols(case: Case, xi: np.ndarray, y: np.ndarray) -> Outcome:
    degree = paper_degree(case.space.dimension, y.size)

    def run() -> Any:
        basis = Basis(case.space, degree)
        return basis, fit_ols(basis.evaluate(xi), y[:, None])

    (basis, fit), seconds = timed(run)
    return Outcome(from_coefficients(case, basis, fit.coefficients), seconds, degree)


def chaospy_ols(case: Case, xi: np.ndarray, y: np.ndarray) -> Outcome:
    joint = case.space.standard_joint
    degree = paper_degree(case.space.dimension, y.size)

    def run() -> Any:
        expansion = cp.generate_expansion(degree, joint, normed=True)
        return expansion, cp.fit_regression(expansion, xi, y, retall=1)

    (expansion, (surrogate, coefficients)), seconds = timed(run)
    std = float(np.sqrt(cp.Var(surrogate, joint)))
    first = np.asarray(cp.FirstOrderSobol(expansion, coefficients), dtype=float)
    total = np.asarray(cp.TotalOrderSobol(expansion, coefficients), dtype=float)
    return Outcome(errors(case, float(cp.E(surrogate, joint)), std, first, total), seconds, degree)


class OpenTurnsLars:
    """OpenTURNS' LARS + corrected LOO PCE of one design, at any total degree.

    The distribution and the samples are given (as uqmob is given its parameter space and
    arrays); the polynomial basis factory is built once, like uqmob's :class:`Basis`, and its time
    (:attr:`basis_seconds`) is part of every fit's time, and counted once in a search.
    """

    def __init__(self, case: Case, x: np.ndarray, y: np.ndarray) -> None:
        import openturns as ot

        self.ot, self.case = ot, case
        marginals = []
        for p in case.space.parameters:
            n = p.numbers
            if p.distribution == "uniform":
                marginals.append(ot.Uniform(n["lower"], n["upper"]))
            else:
                marginals.append(ot.Normal(n["mean"], n["std"]))
        self.distribution = ot.JointDistribution(marginals)
        self.x, self.y = ot.Sample(x.T), ot.Sample(y[:, None])

        def basis() -> Any:
            enumerate_function = ot.LinearEnumerateFunction(case.space.dimension)
            families = [ot.StandardDistributionPolynomialFactory(m) for m in marginals]
            return enumerate_function, ot.OrthogonalProductPolynomialFactory(families, enumerate_function)

        (self.enumerate_function, self.basis), self.basis_seconds = timed(basis)

    def fit(self, degree: int) -> tuple[Outcome, float]:
        """The outcome at ``degree``, and OpenTURNS' corrected LOO error of the model it selected."""
        ot = self.ot

        def run() -> Any:
            size = self.enumerate_function.getBasisSizeFromTotalDegree(degree)
            selection = ot.LeastSquaresMetaModelSelectionFactory(ot.LARS(), ot.CorrectedLeaveOneOut())
            algorithm = ot.FunctionalChaosAlgorithm(
                self.x,
                self.y,
                self.distribution,
                ot.FixedStrategy(self.basis, size),
                ot.LeastSquaresStrategy(selection),
            )
            algorithm.run()
            return algorithm.getResult()

        result, seconds = timed(run)
        d = self.case.space.dimension
        sobol = ot.FunctionalChaosSobolIndices(result)
        first = np.array([sobol.getSobolIndex(i) for i in range(d)])
        total = np.array([sobol.getSobolTotalIndex(i) for i in range(d)])
        vector = ot.FunctionalChaosRandomVector(result)
        mean = float(vector.getMean()[0])
        std = float(np.sqrt(vector.getCovariance()[0, 0]))
        # The error history is the corrected LOO along the LARS path; the selected model is its
        # minimum (relative to the sample variance with n - 1: uqmob's value times (n - 1) / n).
        own_loo = float(np.min(np.asarray(result.getErrorHistory())))
        outcome = Outcome(errors(self.case, mean, std, first, total), self.basis_seconds + seconds, degree)
        return outcome, own_loo


def openturns_search(fits: dict[int, tuple[Outcome, float]], basis_seconds: float) -> Outcome:
    """OpenTURNS choosing its degree by its own corrected LOO, by uqmob's rule (DegreeSearch).

    ``fits`` holds OpenTURNS at every degree, in the order tried; the search stops where uqmob's
    would, and its time is the sum over the degrees it had to fit (the basis factory, part of
    each fit's time, is built once).
    """
    degrees = sorted(fits)
    search = DegreeSearch()
    for q in degrees:
        search.offer(score(np.array([fits[q][1]])))
        if search.stopped:
            break
    tried = degrees[: search.offered]
    chosen = fits[degrees[search.best_index]][0]
    seconds = sum(fits[q][0].seconds - basis_seconds for q in tried) + basis_seconds
    return Outcome(chosen.errors, seconds, chosen.degree, len(tried))


# -- comparison ------------------------------------------------------------------------------------
def _degrees(outcomes: list[Outcome]) -> str:
    chosen = ", ".join(str(o.degree) for o in outcomes)
    if outcomes[0].fitted is None:
        return f"degrees {chosen}"
    return f"degrees {chosen}; fitted {', '.join(str(o.fitted) for o in outcomes)}"


def compare(case: Case) -> list[dict]:
    rows = []
    for n in BUDGETS:
        outcomes: dict[str, list[Outcome]] = {}
        designs = []
        ot_fits: list[dict[int, tuple[Outcome, float]]] = []
        for seed in range(DESIGNS):
            u = qmc.LatinHypercube(d=case.space.dimension, rng=np.random.default_rng(seed)).random(n).T
            xi = case.space.from_unit_cube(u)
            x = case.space.to_physical(xi)
            y = case.model(x)
            designs.append((xi, y))
            for name, outcome in (
                ("uqmob lars auto", uqmob_search(case, xi, y, fit_lars)),
                ("uqmob omp auto", uqmob_search(case, xi, y, fit_omp)),
                ("uqmob ols", uqmob_ols(case, xi, y)),
                ("chaospy ols", chaospy_ols(case, xi, y)),
            ):
                outcomes.setdefault(name, []).append(outcome)
            ot = OpenTurnsLars(case, x, y)
            fits = {q: ot.fit(q) for q in range(1, case.max_degree + 1)}
            ot_fits.append(fits)
            outcomes.setdefault("openturns lars search", []).append(openturns_search(fits, ot.basis_seconds))
        median_sobol = {q: float(np.median([f[q][0].errors[0] for f in ot_fits])) for q in ot_fits[0]}
        oracle = min(median_sobol, key=median_sobol.__getitem__)
        outcomes["openturns lars at the oracle degree"] = [f[oracle][0] for f in ot_fits]
        outcomes[f"uqmob lars at degree {oracle}"] = [uqmob_lars_at(case, xi, y, oracle) for xi, y in designs]

        error = {name: np.median([o.errors for o in v], axis=0) for name, v in outcomes.items()}
        seconds = {name: float(np.median([o.seconds for o in v])) for name, v in outcomes.items()}
        # contender -> (the contender it is held against, how the two targets name it)
        targets = {
            "uqmob lars auto": ("openturns lars search", "OpenTURNS search", "OpenTURNS whole search"),
            f"uqmob lars at degree {oracle}": (
                "openturns lars at the oracle degree",
                f"OpenTURNS at degree {oracle}",
                f"OpenTURNS at degree {oracle}",
            ),
        }
        for name, v in outcomes.items():
            label = f"{case.name} n={n} {name} ({_degrees(v)})"
            if name == "openturns lars at the oracle degree":
                label = f"{case.name} n={n} {name} {oracle} (uses the analytic answer)"
            if name in targets:
                reference, error_target, time_target = targets[name]
                sobol_ok = bool(error[name][0] <= error[reference][0] * (1 + TIE_RTOL))
                time_ok = bool(seconds[name] <= TIME_RATIO * seconds[reference])
                error_target, time_target = f"<= {error_target}", f"<= 2x {time_target}"
            else:
                sobol_ok = time_ok = None
                error_target = time_target = ""
            rows.append(row(f"{label}: Sobol error", float(error[name][0]), "abs", error_target, sobol_ok))
            rows.append(row(f"{label}: mean error / std", float(error[name][1]), "rel"))
            rows.append(row(f"{label}: std error / std", float(error[name][2]), "rel"))
            what = "whole search time" if name == "openturns lars search" else "fit time"
            rows.append(row(f"{label}: {what}", seconds[name], "s", time_target, time_ok))
    return rows


def time_series() -> list[dict]:
    """A smooth 10-output x 600-step series of 4 inputs, fitted as ``PCEMethod.analyze`` does."""
    space = ParameterSpace.from_mapping(
        {f"x{i}": {"distribution": "uniform", "lower": -1.0, "upper": 1.0} for i in range(4)}
    )
    n, steps, outputs = 200, 600, 10
    u = qmc.LatinHypercube(d=4, rng=np.random.default_rng(0)).random(n).T
    xi = space.from_unit_cube(u)
    t = np.linspace(0.0, 1.0, steps)
    series = []
    for k in range(outputs):
        speed = 1 + 0.3 * xi[0] + 0.1 * k * xi[1] * xi[2]
        series.append(np.sin(np.outer(speed, t) * (2 + k / 3)) * (1 + 0.2 * xi[3, :, None]))
    y = np.concatenate(series, axis=1)
    basis = Basis(space, 6)
    psi, alpha = basis.evaluate(xi), basis.multi_indices
    per_variable = [slice(k * steps, (k + 1) * steps) for k in range(outputs)]
    step = 300
    one_step_columns = y[:, step::steps]  # the 10 outputs at one time step
    one_step = best_time(
        lambda: fit_expansion(psi, alpha, one_step_columns, [slice(k, k + 1) for k in range(10)], "lars", 6)
    )
    columns = [
        best_time(lambda k=k: fit_lars(psi, one_step_columns[:, k : k + 1]), repeat=2) for k in range(10)
    ]
    shared = best_time(lambda: fit_expansion(psi, alpha, y, per_variable, "lars", 6))
    single_basis = best_time(lambda: fit_expansion(psi, alpha, y, [slice(0, y.shape[1])], "lars", 6))
    fit = fit_expansion(psi, alpha, y, per_variable, "lars", 6)
    ratio = shared / one_step
    return [
        row(
            "time series: one step's fit of the 10 outputs (10 LARS paths, 200 runs, 210 candidates)",
            one_step,
            "s",
        ),
        row(
            "time series: one column's LARS fit (median over the 10 outputs)", float(np.median(columns)), "s"
        ),
        row(
            "time series: 600 steps x 10 outputs, one shared basis per output (as analyze)",
            shared,
            "s",
            "< 5x one step",
            bool(ratio < 5),
        ),
        row("time series: ratio to one step's fit", ratio, "x", "< 5", bool(ratio < 5)),
        row("time series: ratio to one column's fit", shared / float(np.median(columns)), "x"),
        row("time series: 6000 columns on a single basis", single_basis, "s"),
        row(
            "time series: terms kept per output (median)",
            float(np.median(fit.kept[:, ::steps].sum(axis=0))),
            "terms",
        ),
        row(
            "time series: largest corrected LOO error over the 6000 columns",
            float(np.nanmax(fit.loo_error)),
            "rel",
        ),
    ]


def main() -> None:
    rows = time_series()
    for case in cases():
        rows += compare(case)
    write_results(
        "sparse_pce",
        rows,
        notes=(
            "Median over 3 Latin hypercube designs per budget; each fit's time is its best of 2 calls. "
            "uqmob sparse = LARS (own path on the raw design, as OpenTURNS) or OMP path, OLS refit of "
            "every prefix, corrected LOO picks the terms; 'auto' searches degrees 1..14 / 5 / 6 "
            "(stop after 3 degrees without a better corrected LOO) and its time includes building and "
            "evaluating the basis and every degree tried. OpenTURNS 1.27 (LARS + CorrectedLeaveOneOut) "
            "has no LOO-driven degree search: 'openturns lars search' runs the same degrees with the "
            "same stopping rule on OpenTURNS' own corrected LOO, timed as the sum of every fit the "
            "search needed. "
            "Targets: uqmob lars auto vs that search (error no worse, time <= 2x); uqmob lars at degree "
            "q vs OpenTURNS at degree q (same). q is the oracle degree: the one whose median Sobol error "
            "against the analytic answer is smallest, which no user can know; the oracle row is "
            "information, not a target. OMP and OLS rows are information. Errors within 0.1 % count as "
            "equal. Single-threaded BLAS for all; shared 2-core machine."
        ),
    )


if __name__ == "__main__":
    main()
