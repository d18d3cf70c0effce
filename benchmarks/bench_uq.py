"""Speed of the UQ layer (area "uq").

1. Fit an order-2 PCE to 12 runs x 20 output variables x 10,000 time steps, then mean, std, the x-y
   covariance and the 68 %/95 % ellipses at every step (target: <= 0.5 s together).
2. 10^6 surrogate evaluations of (x, y) at 600 time steps, reduced on the fly to exceedance
   probabilities in blocks of bounded memory (target: <= 5 s), with the peak memory traced and the
   CPU time of all threads (``time.process_time``), which a loaded machine does not inflate.
3. For reference: quantiles of (x, y) at 600 steps from 10^5 surrogate samples (``quantile()``).
4. ``Result.to_dataset()`` as the study runner calls it after every method: 5 variables x 2000
   steps (64 s before stored quantiles were thinned) and the fit benchmark's 20 x 10,000.
"""

from __future__ import annotations

import os
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from _common import best_time, row, write_results

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace

SPACE = ParameterSpace.from_mapping(
    {
        "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0},
        "friction_angle": {"distribution": "normal", "mean": 30.0, "std": 3.0},
    }
)


def synthetic_outputs(design: xr.Dataset, n_time: int, n_vars: int) -> xr.Dataset:
    """Smooth, nonlinear time series of the two inputs: ``x``, ``y`` and ``n_vars - 2`` others."""
    c = (design["cohesion"].values[:, None] - 8000.0) / 1000.0
    phi = (design["friction_angle"].values[:, None] - 30.0) / 3.0
    t = np.linspace(0.0, 60.0, n_time)[None, :]
    variables = {
        "x": (("sample", "time"), t * (0.1 + 0.01 * c + 0.004 * phi * c), {"units": "m"}),
        "y": (("sample", "time"), 0.02 * t * phi + 0.001 * t * c**2, {"units": "m"}),
    }
    for k in range(n_vars - 2):
        variables[f"v{k:02d}"] = (
            ("sample", "time"),
            np.sin(t / (k + 1)) * (1 + 0.1 * c + 0.05 * phi),
            {"units": "1"},
        )
    return xr.Dataset(variables, coords={"time": ("time", t[0], {"units": "s"})})


def fit_and_statistics() -> float:
    method = make_method("pce", SPACE, order=2)
    design = method.design(seed=0)
    outputs = synthetic_outputs(design, 10_000, 20)

    def run() -> None:
        result = method.analyze(design, outputs)
        result.mean()
        result.std()
        result.cov("x", "y")
        result.ellipses("x", "y", (0.68, 0.95))

    return best_time(run)


def surrogate_million() -> tuple[float, float, float]:
    method = make_method("pce", SPACE, order=2)
    design = method.design(seed=0)
    result = method.analyze(design, synthetic_outputs(design, 600, 2))

    def run() -> None:
        result.probability_above("x", 5.0, n_samples=1_000_000, seed=1)
        result.probability_above("y", 0.0, n_samples=1_000_000, seed=1)

    run()  # compile the numba kernel (cached on disk afterwards)
    seconds = best_time(run, repeat=2)
    cpu = time.process_time()
    run()
    cpu = time.process_time() - cpu
    tracemalloc.start()
    run()
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return seconds, cpu, peak


def quantiles_reference() -> float:
    method = make_method("pce", SPACE, order=2)
    design = method.design(seed=0)
    result = method.analyze(design, synthetic_outputs(design, 600, 2))
    return best_time(lambda: result.quantile([0.05, 0.5, 0.95], n_samples=100_000), repeat=2)


def to_dataset_time(n_vars: int, n_time: int) -> float:
    method = make_method("pce", SPACE, order=2)
    design = method.design(seed=0)
    result = method.analyze(design, synthetic_outputs(design, n_time, n_vars))
    return best_time(result.to_dataset, repeat=2)


def main() -> None:
    fit = fit_and_statistics()
    million, cpu, peak = surrogate_million()
    quant = quantiles_reference()
    store_small = to_dataset_time(5, 2000)
    store_large = to_dataset_time(20, 10_000)
    rows = [
        row(
            "PCE fit 12 runs x 20 vars x 10k steps + mean/std/cov/ellipses", fit, "s", "<= 0.5 s", fit <= 0.5
        ),
        row("10^6 surrogate evaluations of (x, y) at 600 steps", million, "s", "<= 5 s", million <= 5.0),
        row("  CPU time of those evaluations (all threads)", cpu, "s", "", None),
        row("  peak traced memory of those evaluations", peak, "MiB", "bounded", None),
        row("quantiles of (x, y) at 600 steps from 10^5 surrogate samples", quant, "s", "", None),
        row("to_dataset() of 12 runs x 5 vars x 2000 steps (stored statistics)", store_small, "s", "", None),
        row("to_dataset() of 12 runs x 20 vars x 10k steps", store_large, "s", "", None),
    ]
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    notes = (
        "2 normal inputs, order-2 PCE (6 terms), synthetic smooth time series; the 10^6 evaluations are "
        "reduced on the fly to P(x > 5 m) and P(y > 0) by a fused numba kernel (2 threads; before this "
        "kernel's rewrite: 12.2 s). to_dataset() stores PCE quantiles from 10^4 surrogate samples at 101 "
        "steps (settings stored_quantile_samples, stored_quantile_steps); before: 10^5 samples at every "
        "step, 64 s for 5 vars x 2000 steps. "
        f"Load average while measuring (1, 5, 15 min) on this 2-core machine: {load}; "
        "other helpers' jobs were running, so wall times are pessimistic."
    )
    write_results("uq", rows, notes=notes)


if __name__ == "__main__":
    main()
