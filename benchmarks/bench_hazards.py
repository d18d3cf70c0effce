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


#: The heading sweep of the must-show "the sweep over headings ranks them the same way the Monte Carlo
#: does" (issue 17): numpy-rover on the paper's 10 deg Toyoura slope, a 20 s drive, a half-plane
#: obstacle (a ditch) just beside the straight (heading 0) mean path, which drifts toward it; turning
#: the heading away (negative) lowers the probability. Also the worked example of docs/hazards.md
#: (its figure: docs/figures/hazards/). Headings above about +15 deg fail runs in 20 s (the rover
#: slides), so the sweep stays at or below 0.
HEADINGS = [-30.0, -15.0, 0.0]


def heading_study(mc_samples: int = 4000) -> dict[str, object]:
    """The heading-sweep study: an order-2 PCE (with the surrogate check) and a Monte Carlo."""
    methods: list[dict[str, object]] = [{"name": "pce", "kind": "pce", "order": 2}]
    if mc_samples:
        methods.append({"name": "mc", "kind": "monte-carlo", "samples": mc_samples})
    return {
        "study": {"name": "heading-sweep", "backend": "numpy-rover", "seed": 7},
        "scenario": {"soil": "toyoura-sand", "slope_deg": 10.0, "wheel_speed_rad_s": 0.3, "duration_s": 20.0},
        "parameters": {
            "cohesion": {"distribution": "normal", "mean": 80.0, "std": 10.0},
            "friction_angle": {"distribution": "normal", "mean": 38.0, "std": 2.38},
        },
        "methods": methods,
        "analysis": {"outputs": ["x", "y", "energy"]},
        "hazards": [
            {"name": "ditch", "kind": "obstacle",
             "vertices": [[-1.0, -0.10], [1.0, -0.10], [1.0, -1.0], [-1.0, -1.0]]},
            {"name": "lane", "kind": "corridor", "path": [[0.0, 0.0], [0.5, 0.0]], "max_distance": 0.2},
        ],
        "scenarios": [{"name": "heading", "sweep": "heading_deg", "values": HEADINGS}],
    }  # fmt: skip


def heading_sweep_ranking(out: Path | None = None, mc_samples: int = 4000) -> None:
    """Rank the heading routes by an order-2 PCE (with its surrogate check) and by a Monte Carlo of
    ``mc_samples`` runs per route, side by side; the two rankings must agree."""
    import json
    import tempfile

    import uqmob

    out = out or Path(tempfile.mkdtemp(prefix="bench-hazard-routes-"))  # the study folder (left there)
    t0 = time.perf_counter()
    uqmob.run(heading_study(mc_samples), out, executor="process")
    wall = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    from uqmob.hazards.routes import rank_routes

    scenarios = summary["scenarios"]
    by = {m: rank_routes(scenarios, method=m) for m in ("pce", "mc")}
    order = {m: [r["scenario"] for r in rows] for m, rows in by.items()}
    inside = all(
        mc["interval_95"][0] <= pce["probability"] <= mc["interval_95"][1]
        for pce in by["pce"]
        for mc in by["mc"]
        if mc["scenario"] == pce["scenario"]
    )
    rows = [
        row(f"heading sweep ({len(HEADINGS)} routes, pce order 2 + mc {mc_samples}) wall time", wall, "s"),
        row("  PCE ranking equals the Monte Carlo's", float(order["pce"] == order["mc"]), "", "1", None),
        row("  every PCE P(any) inside the MC's 95 % interval", float(inside), "", "1", None),
    ]
    notes = (
        "; ".join(
            f"{r['scenario']}: pce {r['probability']:.4g}, mc {m['probability']:.4g} "
            f"[{m['interval_95'][0]:.4g}, {m['interval_95'][1]:.4g}]"
            for r in by["pce"]
            for m in by["mc"]
            if m["scenario"] == r["scenario"]
        )
        + f". Rankings: pce {order['pce']}, mc {order['mc']}. Load {os.getloadavg()[0]:.1f}."
        + f" Study folder: {out}."
    )
    write_results("hazard_routes", rows, notes=notes)


def five_route_sweep() -> None:
    """Issue 17's target: a 5-route sweep of the paper's Case A (lunar simulant, 10 deg, 60 s), an
    order-2 PCE each with its hazards and surrogate checks, under 60 s (serial, one process).

    Headings from the contour line toward downhill: turned uphill by 20 deg the rover slides on
    the study's extreme inputs (the 0.1 % friction angle, 23 deg) and no step converges."""
    import json
    import tempfile

    import uqmob

    study = {
        "study": {"name": "case-a-five-routes", "backend": "numpy-rover", "seed": 5},
        "scenario": {"soil": "lunar-simulant", "slope_deg": 10.0, "duration_s": 60.0},
        "parameters": {
            "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0},
            "friction_angle": {"distribution": "normal", "mean": 37.2, "std": 4.65},
        },
        "methods": [{"name": "pce", "kind": "pce", "order": 2}],
        "analysis": {"outputs": ["x", "y", "roll", "energy"]},
        "hazards": [
            {"name": "ditch", "kind": "obstacle",
             "vertices": [[-1.0, -0.5], [9.0, -0.5], [9.0, -3.0], [-1.0, -3.0]]},
            {"name": "lane", "kind": "corridor", "path": [[0.0, 0.0], [1.0, 0.0]], "max_distance": 0.6},
            {"name": "tip", "kind": "limit", "output": "roll", "above": 25.0},
        ],
        "scenarios": [
            {"name": "heading", "sweep": "heading_deg", "values": [-40.0, -30.0, -20.0, -10.0, 0.0]}
        ],
    }  # fmt: skip
    out = Path(tempfile.mkdtemp(prefix="bench-five-routes-"))
    t0 = time.perf_counter()
    uqmob.run(study, out, report=False)
    wall = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    runs = sum(
        entry["methods"]["pce"]["hazards"]["any"]["model_runs"] for entry in summary["scenarios"].values()
    )
    order = [r["scenario"] for r in summary["ranking"]]
    rows = [
        row("5-route sweep of Case A, order-2 PCE each, hazards and surrogate checks: wall time",
            wall, "s", "< 60 s", wall < 60.0),
        row("  model runs of the five routes (designs and surrogate checks)", runs, ""),
    ]  # fmt: skip
    write_results(
        "hazard_routes5", rows,
        notes=f"Ranking (safest first): {order}. Serial, one process, compile and step search included. "
        f"Load {os.getloadavg()[0]:.1f}.",
    )  # fmt: skip


if __name__ == "__main__":
    if sys.argv[1:2] == ["routes"]:  # the heading sweep against a 4000-run Monte Carlo (minutes)
        heading_sweep_ranking()
    elif sys.argv[1:2] == ["routes5"]:  # the 5-route Case A sweep (issue 17's under-60-s target)
        five_route_sweep()
    else:
        main()
