"""Sparse PCE against plain least squares, chaospy and OpenTURNS (area "sparse_pce").

Three functions with analytic moments and Sobol indices, on the same Latin hypercube designs
(3 designs per budget, 50/100/200/400 runs):

- Ishigami (3 inputs, uniform on [-pi, pi]);
- Sobol' g function (8 inputs, uniform on [0, 1], a = 0, 1, 4.5, 9, 99, 99, 99, 99);
- ``exp(sum a_i xi_i)`` with 5 standard normal inputs, a = 0.5, 0.4, 0.3, 0.2, 0.1 (lognormal
  output: ``S_i = (e^{a_i^2} - 1) / (e^{|a|^2} - 1)``).

Contenders:

- uqmob sparse: ``fit = "lars"`` and ``"omp"`` with a degree search over 1 to the largest degree
  OpenTURNS is run at (``max_order``: corrected LOO picks the degree; nothing tuned per function),
  and, for a like-for-like fit time, uqmob
  LARS at OpenTURNS' oracle degree;
- uqmob OLS and chaospy OLS (``chaospy.fit_regression``): the paper's rule, the largest total
  degree whose term count is at most half the runs;
- OpenTURNS ``FunctionalChaosAlgorithm`` with ``LeastSquaresMetaModelSelectionFactory(LARS(),
  CorrectedLeaveOneOut())`` on a total-degree candidate basis. OpenTURNS has no degree search, so
  it is run at several degrees and reported twice: at the degree its own corrected LOO prefers
  (per design: what a user of OpenTURNS would do), and credited with the degree that turned out
  best *against the analytic answer* (an oracle no user has), per function and budget.

The error is the largest absolute error over all first and total Sobol indices, and the absolute
errors of mean and standard deviation relative to the true standard deviation; each is the median
over the 3 designs. Fit time is the median wall time of one fit (for OpenTURNS at its oracle
degree). Linear algebra runs single-threaded (``OPENBLAS_NUM_THREADS=1``) for every contender: on
this shared 2-core machine multi-threaded BLAS makes small factorisations 100x slower.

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

import chaospy as cp
import numpy as np
from scipy.stats import qmc

sys.path.insert(0, str(Path(__file__).parent))
from _common import best_time, row, write_results

from uqmob.parameters import ParameterSpace
from uqmob.pce.adaptive import choose_degree
from uqmob.pce.basis import Basis, number_of_terms
from uqmob.pce.fit import fit_ols
from uqmob.pce.selection import fit_expansion
from uqmob.pce.sparse import fit_lars, fit_omp
from uqmob.pce.statistics import sobol_indices
from uqmob_analytic.ishigami import Ishigami

BUDGETS = (50, 100, 200, 400)
#: Errors within this relative distance count as equal (the same model up to round-off).
TIE_RTOL = 1e-3
DESIGNS = 3


@dataclass(frozen=True)
class Case:
    name: str
    space: ParameterSpace
    model: Callable[[np.ndarray], np.ndarray]  # physical points (d, n) -> (n,)
    mean: float
    std: float
    first: np.ndarray
    total: np.ndarray
    ot_degrees: tuple[int, ...]
    max_degree: int  # uqmob searches degrees 1..max_degree: the largest OpenTURNS is run at


def ishigami() -> Case:
    uniform = {"distribution": "uniform", "lower": -np.pi, "upper": np.pi}
    space = ParameterSpace.from_mapping({f"x{i}": uniform for i in (1, 2, 3)})
    exact = Ishigami.analytic()

    def model(x: np.ndarray) -> np.ndarray:
        return np.sin(x[0]) + 7 * np.sin(x[1]) ** 2 + 0.1 * x[2] ** 4 * np.sin(x[0])

    first = np.array([exact["first"][n] for n in space.names])
    total = np.array([exact["total"][n] for n in space.names])
    return Case(
        "ishigami",
        space,
        model,
        exact["mean"],
        np.sqrt(exact["variance"]),
        first,
        total,
        (6, 8, 10, 12, 14),
        14,
    )


def g_function() -> Case:
    a = np.array([0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0])
    space = ParameterSpace.from_mapping(
        {f"x{i}": {"distribution": "uniform", "lower": 0.0, "upper": 1.0} for i in range(8)}
    )

    def model(x: np.ndarray) -> np.ndarray:
        return np.prod((np.abs(4 * x - 2) + a[:, None]) / (1 + a[:, None]), axis=0)

    partial = 1 / (3 * (1 + a) ** 2)
    variance = np.prod(1 + partial) - 1
    first = partial / variance
    total = partial * np.prod(1 + partial) / (1 + partial) / variance
    return Case("g-function-8", space, model, 1.0, np.sqrt(variance), first, total, (2, 3, 4, 5), 5)


def exp_normal() -> Case:
    a = np.array([0.5, 0.4, 0.3, 0.2, 0.1])
    space = ParameterSpace.from_mapping(
        {f"x{i}": {"distribution": "normal", "mean": 0.0, "std": 1.0} for i in range(5)}
    )

    def model(x: np.ndarray) -> np.ndarray:
        return np.exp(a @ x)

    s2 = float(a @ a)
    variance = np.exp(s2) * (np.exp(s2) - 1)
    first = np.expm1(a**2) / np.expm1(s2)
    total = 1 - np.exp(s2) * np.expm1(s2 - a**2) / variance
    return Case(
        "exp-normal-5", space, model, np.exp(s2 / 2), np.sqrt(variance), first, total, (2, 3, 4, 5, 6), 6
    )


# -- statistics of one expansion -------------------------------------------------------------------
def errors(case: Case, mean: float, std: float, first: np.ndarray, total: np.ndarray) -> np.ndarray:
    """[Sobol error, mean error / std, std error / std]."""
    sobol = max(np.abs(first - case.first).max(), np.abs(total - case.total).max())
    return np.array([sobol, abs(mean - case.mean) / case.std, abs(std - case.std) / case.std])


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
def uqmob_sparse(case: Case, xi: np.ndarray, y: np.ndarray, fit: Callable) -> np.ndarray:
    basis = Basis(case.space, case.max_degree)
    choice = choose_degree(basis.evaluate(xi), basis.multi_indices, y[:, None], fit)
    return from_coefficients(case, basis, choice.fit.coefficients)


def uqmob_lars_at(case: Case, xi: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    basis = Basis(case.space, degree)
    return from_coefficients(case, basis, fit_lars(basis.evaluate(xi), y[:, None]).coefficients)


def uqmob_ols(case: Case, xi: np.ndarray, y: np.ndarray) -> np.ndarray:
    basis = Basis(case.space, paper_degree(case.space.dimension, y.size))
    return from_coefficients(case, basis, fit_ols(basis.evaluate(xi), y[:, None]).coefficients)


def chaospy_ols(case: Case, xi: np.ndarray, y: np.ndarray) -> np.ndarray:
    joint = case.space.standard_joint
    expansion = cp.generate_expansion(paper_degree(case.space.dimension, y.size), joint, normed=True)
    surrogate, coefficients = cp.fit_regression(expansion, xi, y, retall=1)
    std = float(np.sqrt(cp.Var(surrogate, joint)))
    first = np.asarray(cp.FirstOrderSobol(expansion, coefficients), dtype=float)
    total = np.asarray(cp.TotalOrderSobol(expansion, coefficients), dtype=float)
    return errors(case, float(cp.E(surrogate, joint)), std, first, total)


def openturns_lars(case: Case, x: np.ndarray, y: np.ndarray, degree: int) -> tuple[np.ndarray, float]:
    """Errors, and OpenTURNS' own corrected LOO error of the selected model."""
    import openturns as ot

    marginals = []
    for p in case.space.parameters:
        n = p.numbers
        if p.distribution == "uniform":
            marginals.append(ot.Uniform(n["lower"], n["upper"]))
        else:
            marginals.append(ot.Normal(n["mean"], n["std"]))
    distribution = ot.JointDistribution(marginals)
    d = case.space.dimension
    enumerate_function = ot.LinearEnumerateFunction(d)
    families = [ot.StandardDistributionPolynomialFactory(m) for m in marginals]
    basis = ot.OrthogonalProductPolynomialFactory(families, enumerate_function)
    size = enumerate_function.getBasisSizeFromTotalDegree(degree)
    selection = ot.LeastSquaresMetaModelSelectionFactory(ot.LARS(), ot.CorrectedLeaveOneOut())
    algorithm = ot.FunctionalChaosAlgorithm(
        ot.Sample(x.T),
        ot.Sample(y[:, None]),
        distribution,
        ot.FixedStrategy(basis, size),
        ot.LeastSquaresStrategy(selection),
    )
    algorithm.run()
    result = algorithm.getResult()
    sobol = ot.FunctionalChaosSobolIndices(result)
    first = np.array([sobol.getSobolIndex(i) for i in range(d)])
    total = np.array([sobol.getSobolTotalIndex(i) for i in range(d)])
    vector = ot.FunctionalChaosRandomVector(result)
    mean = float(vector.getMean()[0])
    std = float(np.sqrt(vector.getCovariance()[0, 0]))
    return errors(case, mean, std, first, total), float(np.min(np.asarray(result.getErrorHistory())))


def timed(fn: Callable[..., np.ndarray], *args: object) -> tuple[np.ndarray, float]:
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def compare(case: Case) -> list[dict]:
    rows = []
    for n in BUDGETS:
        results: dict[str, list[np.ndarray]] = {}
        times: dict[str, list[float]] = {}
        designs = []
        ot_runs: dict[int, list[tuple[np.ndarray, float, float]]] = {}  # degree -> (errors, own LOO, s)
        for seed in range(DESIGNS):
            u = qmc.LatinHypercube(d=case.space.dimension, rng=np.random.default_rng(seed)).random(n).T
            xi = case.space.from_unit_cube(u)
            x = case.space.to_physical(xi)
            y = case.model(x)
            designs.append((xi, y))
            contenders: dict[str, Callable[[Case, np.ndarray, np.ndarray], np.ndarray]] = {
                "uqmob lars auto": lambda c, xi, y: uqmob_sparse(c, xi, y, fit_lars),
                "uqmob omp auto": lambda c, xi, y: uqmob_sparse(c, xi, y, fit_omp),
                "uqmob ols": uqmob_ols,
                "chaospy ols": chaospy_ols,
            }
            for name, fn in contenders.items():
                err, seconds = timed(fn, case, xi, y)
                results.setdefault(name, []).append(err)
                times.setdefault(name, []).append(seconds)
            for degree in case.ot_degrees:
                (err, own_loo), seconds = timed(openturns_lars, case, x, y, degree)
                ot_runs.setdefault(degree, []).append((err, own_loo, seconds))
        # OpenTURNS at the degree its own corrected LOO prefers, design by design.
        own = [min(case.ot_degrees, key=lambda q, i=i: ot_runs[q][i][1]) for i in range(DESIGNS)]
        results["openturns lars (own LOO degree)"] = [ot_runs[q][i][0] for i, q in enumerate(own)]
        times["openturns lars (own LOO degree)"] = [ot_runs[q][i][2] for i, q in enumerate(own)]
        best_degree = min(case.ot_degrees, key=lambda q: np.median([r[0][0] for r in ot_runs[q]]))
        oracle = "openturns lars (oracle degree)"
        results[oracle] = [r[0] for r in ot_runs[best_degree]]
        times[oracle] = [r[2] for r in ot_runs[best_degree]]
        same_degree = f"uqmob lars at degree {best_degree}"
        for xi, y in designs:
            err, seconds = timed(uqmob_lars_at, case, xi, y, best_degree)
            results.setdefault(same_degree, []).append(err)
            times.setdefault(same_degree, []).append(seconds)
        median = {name: np.median(np.array(v), axis=0) for name, v in results.items()}
        ot_sobol, ot_time = median[oracle][0], float(np.median(times[oracle]))
        for name, err in median.items():
            seconds = float(np.median(times[name]))
            label = f"{case.name} n={n} {name}" + (f" (degree {best_degree})" if name == oracle else "")
            if name.endswith("own LOO degree)"):
                label += f" (degrees {', '.join(map(str, own))})"
            sparse = name.startswith("uqmob lars") or name.startswith("uqmob omp")
            rows.append(
                row(
                    f"{label}: Sobol error",
                    float(err[0]),
                    "abs",
                    "<= OpenTURNS oracle" if sparse else "",
                    bool(err[0] <= ot_sobol * (1 + TIE_RTOL)) if sparse else None,
                )
            )
            rows.append(row(f"{label}: mean error / std", float(err[1]), "rel"))
            rows.append(row(f"{label}: std error / std", float(err[2]), "rel"))
            rows.append(
                row(
                    f"{label}: fit time",
                    seconds,
                    "s",
                    "<= 2x OpenTURNS oracle" if sparse else "",
                    bool(seconds <= 2 * ot_time) if sparse else None,
                )
            )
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
    for case in (ishigami(), g_function(), exp_normal()):
        rows += compare(case)
    write_results(
        "sparse_pce",
        rows,
        notes=(
            "Median over 3 Latin hypercube designs per budget. uqmob sparse = LARS (own path on the raw "
            "design, as OpenTURNS) or OMP path, OLS refit of every prefix, corrected LOO picks terms and "
            "degree (max_order search, patience 3). OLS contenders use the paper's rule (terms <= runs/2). "
            "OpenTURNS 1.27: LARS + CorrectedLeaveOneOut at a fixed degree, shown at the degree its own "
            "LOO prefers and at the oracle degree (best against the analytic answer); targets compare "
            "with the oracle. uqmob auto times include basis building and the whole degree search; "
            "'uqmob lars at degree q' is the like-for-like time. uqmob searches the same degree range "
            "OpenTURNS is run at. Errors within 0.1 % of OpenTURNS' count as equal. Single-threaded "
            "BLAS for all; shared, loaded 2-core machine."
        ),
    )


if __name__ == "__main__":
    main()
