"""Speed of the hazard estimators (area "hazards").

1. Hazard probabilities from 10^6 surrogate samples (2^20 scrambled-Sobol points) of a 60 s path
   (121 steps x the outputs used: x, y, roll) of an order-2 PCE in two inputs, five hazards at once
   (a circular and a polygonal obstacle, a corridor, a goal with a deadline, a sustained roll limit),
   first passage over time and the margins the surrogate check needs (target: < 5 s).
2. Subset simulation to a probability of 10^-6 on such a surrogate (target: < 10 s), its estimate,
   coefficient of variation and limit-state calls, next to the exact value.

The path is synthetic (smooth, nonlinear in the inputs) so the benchmark needs no simulator.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr
from scipy import stats

sys.path.insert(0, str(Path(__file__).parent))
from _common import row, write_results

from uqmob.hazards.estimate import sample_surrogate
from uqmob.hazards.paths import PathSurrogate
from uqmob.hazards.spec import parse_hazards
from uqmob.hazards.subset import subset_simulation
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace

SPACE = ParameterSpace.from_mapping(
    {
        "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0},
        "friction_angle": {"distribution": "normal", "mean": 37.0, "std": 4.0},
    }
)
TIME = np.linspace(0.0, 60.0, 121)

HAZARDS = [
    {"name": "rock", "kind": "obstacle", "center": [5.0, -1.0], "radius": 0.4, "footprint_radius": 0.35},
    {"name": "ridge", "kind": "obstacle", "vertices": [[3.0, 0.6], [4.0, 0.6], [4.0, 1.5], [3.0, 1.5]]},
    {"name": "lane", "kind": "corridor", "path": [[0.0, 0.0], [6.0, 0.0]], "max_distance": 1.0},
    {"name": "goal", "kind": "goal", "center": [6.0, 0.0], "radius": 0.5, "deadline_s": 60.0},
    {"name": "tip", "kind": "limit", "output": "roll", "above": 12.0, "sustained_s": 2.0},
]


def fitted_pce() -> tuple[object, xr.Dataset]:
    method = make_method("pce", SPACE, order=2)
    design = method.design(seed=0)
    c = (design["cohesion"].values[:, None] - 8000.0) / 1000.0
    phi = (design["friction_angle"].values[:, None] - 37.0) / 4.0
    t = TIME[None, :]
    outputs = xr.Dataset(
        {
            "x": (("sample", "time"), t * (0.1 + 0.005 * phi - 0.002 * c * phi), {"units": "m"}),
            "y": (("sample", "time"), t * (-0.01 * phi + 0.004 * c + 0.002 * phi**2), {"units": "m"}),
            "roll": (("sample", "time"), 10.0 + 0.5 * phi + 0.2 * c * np.sin(t / 10), {"units": "deg"}),
        },
        coords={"time": ("time", TIME, {"units": "s"})},
    )
    return method.analyze(design, outputs), outputs


def main() -> None:
    result, _ = fitted_pce()
    specs, problems = parse_hazards(HAZARDS, "bench")
    assert not problems, problems
    hazards = [s.hazard for s in specs]
    paths = PathSurrogate(result, ["x", "y", "roll"])
    sample_surrogate(hazards, paths, 2**10)  # compile the geometry kernels outside the timing
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    sampled = sample_surrogate(hazards, paths, 10**6)
    million = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    shares = {name: counts[-1] / sampled.n for name, counts in sampled.counts.items()}

    # subset simulation to 1e-6: the lateral position at 60 s is linear in the (standard normal)
    # inputs, so the exact probability of a half-plane is known
    half = stats.norm.isf(1e-6)
    lateral = float(np.hypot(0.01 * 60, 0.004 * 60))
    edge = half * lateral
    wall = parse_hazards(
        [{"name": "wall", "kind": "obstacle", "vertices": [[-9, edge], [99, edge], [99, 99], [-9, 99]]}],
        "bench",
    )[0][0].hazard
    linear = make_method("pce", SPACE, order=1)
    design = linear.design(seed=0)
    c = (design["cohesion"].values[:, None] - 8000.0) / 1000.0
    phi = (design["friction_angle"].values[:, None] - 37.0) / 4.0
    t = TIME[None, :]
    straight = xr.Dataset(
        {
            "x": (("sample", "time"), 0.1 * t + 0 * c, {"units": "m"}),
            "y": (("sample", "time"), t * (-0.01 * phi + 0.004 * c), {"units": "m"}),
        },
        coords={"time": TIME},
    )
    line_paths = PathSurrogate(linear.analyze(design, straight), ["x", "y"])
    from uqmob.hazards.evaluate import judge
    from uqmob.hazards.paths import standard_from_normal

    def g(u: np.ndarray) -> np.ndarray:
        values = line_paths.evaluate(standard_from_normal(SPACE, u))
        return judge([wall], values, TIME).margin["wall"]

    t0 = time.perf_counter()
    ss = subset_simulation(g, 2, n_per_level=2000, seed=1)
    subset_time = time.perf_counter() - t0
    error = abs(ss.probability - 1e-6) / (ss.cov * 1e-6)

    rows = [
        row(
            "hazard probabilities, 10^6 surrogate paths x 121 steps, 5 hazards",
            million,
            "s",
            "< 5 s",
            million < 5,
        ),
        row("  CPU time of those (all threads)", cpu, "s", "", None),
        row(
            "subset simulation to 1e-6 on a surrogate (2000 per level)",
            subset_time,
            "s",
            "< 10 s",
            subset_time < 10,
        ),
        row("  its estimate / exact 1e-6", ss.probability / 1e-6, "", "", None),
        row("  its coefficient of variation", ss.cov, "", "", None),
        row("  |estimate - exact| in its own cov", error, "", "< 3", error < 3),
        row("  limit-state calls (surrogate paths)", ss.evaluations, "", "", None),
    ]
    notes = (
        f"Surrogate paths: {sampled.n} (2^20) scrambled-Sobol points; shares at 60 s: "
        + ", ".join(f"{k} {v:.3g}" for k, v in shares.items())
        + f". Subset simulation: {len(ss.thresholds)} levels. Load average when measured: "
        + f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (the wall time needs a quiet machine; "
        + "the CPU time is what this process used)."
    )
    write_results("hazards", rows, notes=notes)


if __name__ == "__main__":
    main()
