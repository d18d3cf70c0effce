"""uqmob's surrogates and Sobol estimators next to OpenTURNS and SALib (area "peers").

Four test cases, each at 50, 100, 200 and 400 runs (one design per budget, seed 0):

- Ishigami (3 inputs uniform on [-pi, pi]; analytic reference);
- Sobol' g function (8 inputs uniform on [0, 1], a = 0, 1, 4.5, 9, 99, 99, 99, 99; analytic);
- borehole (8 inputs, normal, lognormal and uniform marginals; reference from 10^6 Monte Carlo
  runs for mean and std, and Saltelli's estimators at N = 2^17 (1.3 10^6 runs) for the totals);
- one rover output: numpy-rover's lateral drift y after 20 s on the paper's Case A slope (cohesion and
  friction angle normal, Table I); reference from 2^14 Monte Carlo runs (moments) and Saltelli's
  estimators at N = 2^11 (S_T), so errors below about 0.02 std / 0.02 S_T are the reference's own.

Errors: ``|mean - ref| / ref std``, ``|std - ref std| / ref std`` and the largest
``|S_T,i - ref S_T,i|``. Contenders (same Latin hypercube design for every surrogate):

- uqmob ``pce`` OLS with the degree searched by corrected LOO (``order = 1, max_order = 8`` for 3
  inputs, 4 for 8); uqmob ``pce`` LARS likewise (``max_order`` 12 and 5);
- uqmob ``kriging`` (Matérn 5/2, linear trend, no restart) and ``sobol-sampling`` (base size
  ``N = runs // (d + 2)``, scrambled Sobol');
- OpenTURNS ``FunctionalChaosAlgorithm`` with LARS and corrected LOO on a total-degree basis of a
  fixed degree (10 for Ishigami, 3 for 8 inputs: OpenTURNS chooses no degree itself);
  OpenTURNS Gaussian-process regression (``GaussianProcessFitter`` + ``GaussianProcessRegression``,
  Matérn 5/2, linear trend), statistics of its metamodel by 2 10^4 samples and Saltelli at N = 2048;
- SALib's Saltelli sampling and ``sobol.analyze`` (first and total only), ``N = runs // (d + 2)``.

Times are single fits on a shared machine: noisy, compare them within one run only.
"""

from __future__ import annotations

import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from _common import row, write_results

from uqmob.designs import make_design
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.sensitivity.saltelli import saltelli_design, sobol_estimates
from uqmob_analytic import functions

BUDGETS = (50, 100, 200, 400)
G_A = np.array([0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0])


@dataclass
class Case:
    name: str
    space: ParameterSpace
    model: Callable[[np.ndarray], np.ndarray]  # physical (d, n) -> (n,)
    mean: float
    std: float
    total: np.ndarray
    max_ols: int
    max_lars: int
    ot_degree: int
    ot_marginals: Callable[[], list[Any]]


def _lognormal_moments(mu: float, sigma: float) -> tuple[float, float]:
    mean = float(np.exp(mu + sigma**2 / 2))
    return mean, mean * float(np.sqrt(np.exp(sigma**2) - 1))


BOREHOLE_LN = (7.71, 1.0056)
BOREHOLE = {
    "rw": {"distribution": "normal", "mean": 0.10, "std": 0.0161812},
    "r": dict(zip(("mean", "std"), _lognormal_moments(*BOREHOLE_LN), strict=True), distribution="lognormal"),
    "tu": {"distribution": "uniform", "lower": 63070.0, "upper": 115600.0},
    "hu": {"distribution": "uniform", "lower": 990.0, "upper": 1110.0},
    "tl": {"distribution": "uniform", "lower": 63.1, "upper": 116.0},
    "hl": {"distribution": "uniform", "lower": 700.0, "upper": 820.0},
    "l": {"distribution": "uniform", "lower": 1120.0, "upper": 1680.0},
    "kw": {"distribution": "uniform", "lower": 9855.0, "upper": 12045.0},
}


def borehole(x: np.ndarray) -> np.ndarray:
    """Water flow through a borehole [m^3/yr] (Harper & Gupta 1983)."""
    rw, r, tu, hu, tl, hl, length, kw = x
    log_ratio = np.log(r / rw)
    return (
        2 * np.pi * tu * (hu - hl) / (log_ratio * (1 + 2 * length * tu / (log_ratio * rw**2 * kw) + tu / tl))
    )


#: The rover output: numpy-rover's lateral drift y [m] after 20 s on the paper's Case A slope.
ROVER_SCENARIO = {
    "soil": "lunar-simulant", "slope_deg": 10.0, "wheel_speed_rad_s": 0.3, "steering_deg": 0.0,
    "duration_s": 20.0, "output_interval_s": 20.0, "dt_s": 0.02,
}  # fmt: skip
ROVER_INPUTS = {
    "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0},
    "friction_angle": {"distribution": "normal", "mean": 37.2, "std": 4.65},
}


class RoverDrift:
    """``(2, n)`` physical inputs -> final y [m]; every distinct point simulated once (contenders share
    designs), in batches of 256."""

    def __init__(self) -> None:
        from uqmob.registry import load_backend

        self.backend = load_backend("numpy-rover")
        self.memo: dict[bytes, float] = {}

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        keys = [x[:, i].tobytes() for i in range(x.shape[1])]
        todo = sorted({i for i, k in enumerate(keys) if k not in self.memo}, key=lambda i: keys[i])
        unique = list({keys[i]: i for i in todo}.values())
        for start in range(0, len(unique), 256):
            idx = unique[start : start + 256]
            inputs = xr.Dataset({name: ("sample", x[k, idx]) for k, name in enumerate(ROVER_INPUTS)})
            out = self.backend.simulate(inputs, ROVER_SCENARIO)
            ok = np.asarray(out["status"].values == "ok")
            y = np.where(ok, out["y"].isel(time=-1).values, np.nan)
            for i, value in zip(idx, y, strict=True):
                self.memo[keys[i]] = float(value)
        return np.array([self.memo[k] for k in keys])


def _rover_case() -> Case:
    import openturns as ot

    space = ParameterSpace.from_mapping(ROVER_INPUTS)
    model = RoverDrift()
    # reference: 2^14 Monte Carlo runs for the moments, Saltelli's estimators on 2^11 x 4 runs for S_T
    rng = np.random.default_rng(2026)
    y = model(space.to_physical(space.from_unit_cube(rng.random((2, 2**14)))))
    design = saltelli_design(space, 2**11, seed=11)
    y_s = model(np.stack([design[n].values for n in space.names]))[:, None]
    _, total = sobol_estimates(y_s, 2)
    return Case(
        "rover drift y (Case A, 20 s)", space, model, float(np.nanmean(y)), float(np.nanstd(y, ddof=1)),
        total[:, 0], 4, 6, 4, lambda: [ot.Normal(8000.0, 1000.0), ot.Normal(37.2, 4.65)],
    )  # fmt: skip


def _cases() -> list[Case]:
    import openturns as ot

    ish = functions.ishigami_statistics()
    g = functions.g_function_statistics(G_A)
    space_b = ParameterSpace.from_mapping(BOREHOLE)
    rng = np.random.default_rng(12345)
    x = space_b.to_physical(space_b.from_unit_cube(rng.random((8, 1_000_000))))
    yb = borehole(x)
    design = saltelli_design(space_b, 2**17, seed=7)
    yb_s = borehole(np.stack([design[n].values for n in space_b.names]))[:, None]
    _, total_b = sobol_estimates(yb_s, 8)
    return [
        Case(
            "Ishigami", ParameterSpace.from_mapping(functions.ishigami_inputs()), functions.ishigami,
            ish.mean, ish.std, ish.total, 8, 12, 10, lambda: [ot.Uniform(-np.pi, np.pi)] * 3,
        ),
        Case(
            "Sobol' g (d = 8)", ParameterSpace.from_mapping(functions.g_function_inputs(8)),
            lambda x: functions.g_function(x, G_A), g.mean, g.std, g.total, 4, 5, 3,
            lambda: [ot.Uniform(0.0, 1.0)] * 8,
        ),
        Case(
            "borehole (d = 8)", space_b, borehole, float(yb.mean()), float(yb.std(ddof=1)), total_b[:, 0],
            4, 5, 3,
            lambda: [
                ot.Normal(0.10, 0.0161812), ot.LogNormal(*BOREHOLE_LN), ot.Uniform(63070.0, 115600.0),
                ot.Uniform(990.0, 1110.0), ot.Uniform(63.1, 116.0), ot.Uniform(700.0, 820.0),
                ot.Uniform(1120.0, 1680.0), ot.Uniform(9855.0, 12045.0),
            ],
        ),
        _rover_case(),
    ]  # fmt: skip


def _errors(case: Case, mean: float, std: float, total: np.ndarray) -> tuple[float, float, float]:
    return (
        abs(mean - case.mean) / case.std,
        abs(std - case.std) / case.std,
        float(np.max(np.abs(np.asarray(total) - case.total))),
    )


def _outputs(case: Case, design: xr.Dataset) -> xr.Dataset:
    y = case.model(np.stack([design[n].values for n in case.space.names]))
    return xr.Dataset({"y": ("sample", y, {"units": "1"})}, coords={"sample": design["sample"]})


def _uqmob(case: Case, kind: str, n: int, **settings: Any) -> tuple[tuple[float, float, float], float]:
    method = make_method(kind, case.space, **settings)
    design = (
        method.design(seed=0)
        if kind == "sobol-sampling"
        else make_design("latin-hypercube", case.space, n, 0)
    )
    outputs = _outputs(case, design)
    t0 = time.perf_counter()
    result = method.analyze(design, outputs)
    seconds = time.perf_counter() - t0
    errors = _errors(
        case, float(result.mean()["y"]), float(result.std()["y"]), result.sobol_total()["y"].values
    )
    return errors, seconds


def _openturns(case: Case, n: int, which: str) -> tuple[tuple[float, float, float], float]:
    import openturns as ot

    design = make_design("latin-hypercube", case.space, n, 0)
    x = np.stack([design[name].values for name in case.space.names]).T
    y = case.model(x.T)
    marginals = case.ot_marginals()
    distribution = ot.JointDistribution(marginals)
    xs, ys = ot.Sample(x), ot.Sample(y[:, None])
    d = case.space.dimension
    t0 = time.perf_counter()
    if which == "chaos":
        enumerate_function = ot.LinearEnumerateFunction(d)
        families = [ot.StandardDistributionPolynomialFactory(m) for m in marginals]
        basis = ot.OrthogonalProductPolynomialFactory(families, enumerate_function)
        size = enumerate_function.getBasisSizeFromTotalDegree(case.ot_degree)
        selection = ot.LeastSquaresMetaModelSelectionFactory(ot.LARS(), ot.CorrectedLeaveOneOut())
        algorithm = ot.FunctionalChaosAlgorithm(
            xs, ys, distribution, ot.FixedStrategy(basis, size), ot.LeastSquaresStrategy(selection)
        )
        algorithm.run()
        result = algorithm.getResult()
        seconds = time.perf_counter() - t0
        sobol = ot.FunctionalChaosSobolIndices(result)
        vector = ot.FunctionalChaosRandomVector(result)
        total = [sobol.getSobolTotalIndex(i) for i in range(d)]
        return _errors(
            case, float(vector.getMean()[0]), float(np.sqrt(vector.getCovariance()[0, 0])), total
        ), seconds
    fitter = ot.GaussianProcessFitter(
        xs, ys, ot.MaternModel([1.0] * d, 2.5), ot.LinearBasisFactory(d).build()
    )
    fitter.run()
    regression = ot.GaussianProcessRegression(fitter.getResult())
    regression.run()
    metamodel = regression.getResult().getMetaModel()
    seconds = time.perf_counter() - t0
    ot.RandomGenerator.SetSeed(0)
    values = np.asarray(metamodel(distribution.getSample(20_000)))[:, 0]
    estimator = ot.SaltelliSensitivityAlgorithm(distribution, 2048, metamodel, False)
    total = np.asarray(estimator.getTotalOrderIndices())
    return _errors(case, float(values.mean()), float(values.std(ddof=1)), total), seconds


def _salib(case: Case, n: int) -> tuple[tuple[float, float, float], float] | None:
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    d = case.space.dimension
    base = 2 ** int(np.floor(np.log2(max(n // (d + 2), 2))))  # SALib wants N = 2^m
    problem = {"num_vars": d, "names": list(case.space.names), "bounds": [[0.0, 1.0]] * d}
    u = sobol_sample.sample(problem, base, calc_second_order=False, seed=0)
    x = case.space.to_physical(case.space.from_unit_cube(u.T))
    y = case.model(x)
    t0 = time.perf_counter()
    indices = sobol_analyze.analyze(problem, y, calc_second_order=False, print_to_console=False, seed=0)
    seconds = time.perf_counter() - t0
    return _errors(case, float(y.mean()), float(y.std(ddof=1)), indices["ST"]), seconds


def kriging_speed() -> tuple[float, float]:
    """uqmob kriging fit (default settings) on 200 runs x 10 outputs of the borehole function."""
    space = ParameterSpace.from_mapping(BOREHOLE)
    design = make_design("latin-hypercube", space, 200, 0)
    x = np.stack([design[n].values for n in space.names])
    outputs = xr.Dataset(
        {f"q{k}": ("sample", borehole(x) * (1 + 0.1 * k) + k * x[2] / 1e4, {"units": "1"}) for k in range(10)}
    )
    method = make_method("kriging", space, samples=200)
    t0, c0 = time.perf_counter(), time.process_time()
    method.analyze(design, outputs)
    return time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    start = time.perf_counter()
    warnings.simplefilter("ignore")  # OpenTURNS' and SALib's own deprecation notes
    table: dict[tuple[str, str, int], tuple[tuple[float, float, float], float]] = {}
    contenders: dict[str, Callable[[Case, int], Any]] = {
        "uqmob PCE OLS": lambda c, n: _uqmob(
            c, "pce", n, order=1, max_order=c.max_ols, design="latin-hypercube", samples=n, sobol_bootstrap=0
        ),
        "uqmob PCE LARS": lambda c, n: _uqmob(
            c, "pce", n, fit="lars", order=1, max_order=c.max_lars, design="latin-hypercube", samples=n,
            sobol_bootstrap=0,
        ),
        "uqmob kriging": lambda c, n: _uqmob(
            c, "kriging", n, samples=n, restarts=0, surrogate_samples=20_000, sobol_samples=2048
        ),
        "uqmob sobol-sampling": lambda c, n: _uqmob(
            c, "sobol-sampling", n, samples=max(2, n // (c.space.dimension + 2)), bootstrap=0
        ),
        "OpenTURNS chaos (LARS)": lambda c, n: _openturns(c, n, "chaos"),
        "OpenTURNS kriging": lambda c, n: _openturns(c, n, "kriging"),
        "SALib Saltelli": _salib,
    }  # fmt: skip
    cases = _cases()
    for case in cases:
        for n in BUDGETS:
            for name, run in contenders.items():
                try:
                    outcome = run(case, n)
                except Exception as exc:  # a contender that cannot fit this budget: a hole in the table
                    print(f"{case.name} {n} {name}: {type(exc).__name__}: {exc}".splitlines()[0])
                    continue
                if outcome is not None:
                    table[(case.name, name, n)] = outcome
                    errors, seconds = outcome
                    print(f"{case.name:18s} {n:4d} {name:24s} mean {errors[0]:.2e} std {errors[1]:.2e} "
                          f"S_T {errors[2]:.2e} {seconds:.3f} s", flush=True)  # fmt: skip
    speed, speed_cpu = kriging_speed()
    total_s = time.perf_counter() - start
    lines = [
        "Errors against the analytic (Ishigami, g) or 10^6-run (borehole) reference, one design per budget "
        "(seed 0): mean and std relative to the reference std; S_T the largest total-index error. "
        "Fit times are single fits on a shared 2-core machine (noisy).",
        "",
        "| function | runs | contender | mean err | std err | max S_T err | fit time [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        for n in BUDGETS:
            for name in contenders:
                if (case.name, name, n) in table:
                    (em, es, et), seconds = table[(case.name, name, n)]
                    lines.append(
                        f"| {case.name} | {n} | {name} | {em:.2g} | {es:.2g} | {et:.2g} | {seconds:.3g} |"
                    )
    _figure(table, cases, list(contenders))
    lines += ["", "![errors against runs](figures/bench_peers.png)", ""]
    rows = [
        # one thread does the work: its CPU time is the wall time on an idle machine
        row(
            "kriging fit, 200 runs x 10 outputs (borehole, d = 8), CPU time",
            speed_cpu,
            "s",
            "< 5 s",
            speed_cpu < 5,
        ),
        row("kriging fit, 200 runs x 10 outputs, wall time (shared machine)", speed, "s", "", None),
        row("whole peer benchmark", total_s, "s", "< 300 s", total_s < 300),
    ]
    write_results("peers", rows, notes="\n".join(lines) + "\n" + READING)


def _figure(table: dict, cases: list[Case], names: list[str]) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 3.6), layout="constrained")
    axes = fig.subplots(1, len(cases))
    for ax, case in zip(axes, cases, strict=True):
        for i, name in enumerate(names):
            points = [
                (n, table[(case.name, name, n)][0][2]) for n in BUDGETS if (case.name, name, n) in table
            ]
            if points:
                ns, errs = zip(*points, strict=True)
                ax.loglog(ns, np.maximum(errs, 1e-6), "o-", color=f"C{i}", label=name)
        ax.set_title(case.name)
        ax.set_xlabel("runs")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("largest total-index error")
    axes[-1].legend(fontsize="x-small")
    FigureCanvasAgg(fig)
    out = Path(__file__).parent.parent / "docs" / "figures" / "bench_peers.png"
    out.parent.mkdir(exist_ok=True)
    fig.savefig(out, dpi=100)


READING = """
**Reading** (of the run above: one design per budget, so single numbers are noisy; re-read it when the
numbers change).

- *Smooth functions, PCE.* On Ishigami uqmob's LARS and OpenTURNS' LARS agree to the digit at 100 runs
  (the same algorithm on the same design); at 50 runs uqmob's degree search gives a total-index error of
  0.04 against OpenTURNS' 0.25 at its fixed degree 10, and at 200-400 runs 3e-6 against 1e-4. On the
  borehole **OpenTURNS wins at 100 runs** (mean error 3e-5 against 8e-4, S_T about equal) and uqmob's
  LARS at 400 (S_T 1e-4 against 2e-4). Least squares (OLS) needs 400 runs on Ishigami to reach 1e-3.
- *Kinks (Sobol' g).* No polynomial does well: uqmob's LARS has the smallest S_T error at 50, 100 and
  400 runs (0.04, 0.008, 0.005), uqmob's kriging at 200 (0.01) and the best mean and std from 100 runs
  on; OpenTURNS' chaos at degree 3 stays at S_T 0.05-0.08 but has the best mean at 100 runs.
- *Kriging.* uqmob's (scikit-learn) kriging has the smaller S_T error in 10 of 12 cases and ties one;
  **OpenTURNS' wins on the g function at 50 runs** (0.07 against 0.19) and is faster up to 100 runs.
  Part of OpenTURNS' S_T error (a floor near 0.02) is its Saltelli estimate on the metamodel with
  N = 2048 plain Monte Carlo points, where uqmob uses scrambled Sobol' points. From 200 runs on
  OpenTURNS' Gaussian-process fit took 2-50 s here, uqmob's 0.6-7 s.
- *A rover output* (numpy-rover's drift after 20 s, smooth in the two soil inputs): every surrogate,
  uqmob's and OpenTURNS', reaches the reference's own uncertainty at 50 runs (mean error 0.015 std,
  about two standard errors of the 2^14-run reference; S_T 1e-3); OpenTURNS' kriging has the smallest
  mean and std errors there, uqmob's the smaller S_T error (3e-3 against 3e-2). A rover study is the
  case surrogates are for: sampling estimators are off by 0.03-0.4 in S_T at these budgets.
- *Sampling estimators.* At 400 runs or fewer, sampling-based total indices are off by 0.03-0.4
  (uqmob) and 0.07-0.9 (SALib): a check for studies of tens of thousands of runs, not a substitute for
  a surrogate. uqmob's and SALib's are each better in 6 of the 12 cases (SALib rounds the base size
  down to a power of two, so it used fewer runs at some budgets).
- *Speed.* uqmob's LARS time includes its degree search (several fits), 0.5-1.6 s at 400 runs,
  against OpenTURNS' single fixed degree at 1.8-3.0 s. Kriging on 200 runs x 10 outputs (8 inputs):
  3.0 s of CPU, within the 5 s target; 11 s of wall time on this machine at load 9 on 2 cores.
- *Not covered:* a rover output (each budget would take minutes of numpy-rover runs); several seeds per
  budget (the sparse-PCE area does three).
"""


if __name__ == "__main__":
    main()
