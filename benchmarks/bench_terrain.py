"""Speed of terrain and random fields (area "terrain").

1. KL expansion of a 256 x 256 grid (0.25 m cells, 64 m x 64 m, correlation length 5 m, 95 % of
   the variance): target under 5 s and 1 GB for each kernel. Peak memory is the peak of Python
   allocations during the build (tracemalloc, which sees numpy's arrays and so LAPACK's work
   arrays passed from scipy), next to the process's peak resident set.
2. Heightmap interpolation throughput, 10^4 points per call (2500 samples x 4 wheels), for Keys'
   cubic convolution against scipy's RectBivariateSpline (height + gradient), side by side.
3. Per-step costs a rover batch would pay: a 20-mode field at 500 x 4 wheels, a soil-class lookup.
4. numpy-rover on the map: a 500-run Monte Carlo (cohesion and friction angle, 60 s at 20 ms, in
   batches of the backend's preferred 256) of the crater-wall traverse (heightmap + soil map,
   studies/crater-wall-traverse.toml's scenario at the paper's 0.3 rad/s) against the planar Case A,
   and the same with a 20-mode cohesion field (squared-exponential, 3 m): targets 1.3x and 1.6x
   Case A's time, memory under 2 GB (peak resident set of the process). ``BENCH_TERRAIN_RUNS``
   sets the number of runs (default 500).
"""

from __future__ import annotations

import os
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from _common import best_time, row, write_results

from uqmob.fields.kl import kl_expansion
from uqmob_terrain import HeightmapTerrain, SoilClassMap

DATA = Path(__file__).parents[1] / "studies" / "data" / "terrain"


def kl_rows() -> list[dict]:
    x = y = np.arange(256) * 0.25
    rows = []
    for kernel in ("squared-exponential", "exponential", "matern-3/2"):
        tracemalloc.start()
        t0 = time.perf_counter()
        kl = kl_expansion(kernel, 5.0, x, y, variance_captured=0.95)
        seconds = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        label = f"KL 256x256 {kernel} ({kl.method}, {kl.n_modes} modes, {kl.variance_captured:.3f})"
        rows.append(row(f"{label}: time", seconds, "s", "< 5 s", seconds < 5.0))
        rows.append(row(f"{label}: peak traced memory", peak, "MiB", "< 1024 MiB", peak < 1024))
    return rows


def interpolation_rows() -> list[dict]:
    rng = np.random.default_rng(0)
    px, py = rng.uniform(-5, 35, (2500, 4)), rng.uniform(-10, 10, (2500, 4))
    rows, times = [], {}
    for method in ("cubic-convolution", "spline"):
        terrain = HeightmapTerrain.from_file(DATA / "crater.nc", method=method)  # type: ignore[arg-type]
        times[method] = best_time(lambda t=terrain: t.height_and_normal(px, py), repeat=20)
        rows.append(row(f"heightmap {method}: height + normal of 10^4 points", times[method] * 1e3, "ms"))
        rows.append(row(f"heightmap {method}: throughput", px.size / times[method] / 1e6, "Mpt/s"))
    rows.append(
        row("spline time / cubic-convolution time", times["spline"] / times["cubic-convolution"], "x")
    )
    return rows


def per_step_rows() -> list[dict]:
    x, y = np.linspace(-5, 35, 161), np.linspace(-10, 10, 81)
    kl = kl_expansion("squared-exponential", 5.0, x, y, n_modes=20)
    rng = np.random.default_rng(1)
    xi = rng.standard_normal((500, 20))
    wx, wy = rng.uniform(-5, 35, (500, 4)), rng.uniform(-10, 10, (500, 4))
    field = best_time(lambda: kl.realise_per_sample(xi, wx, wy), repeat=20)
    classes = np.ones((161, 81), dtype=int)
    classes[60:100, 20:40] = 2
    soil_map = SoilClassMap(x, y, classes, {1: "lunar-simulant", 2: "toyoura-sand"})
    lookup = best_time(lambda: soil_map.soil_at(wx, wy), repeat=20)
    return [
        row("20-mode field at 500 x 4 wheels (one rover step)", field * 1e3, "ms"),
        row("soil-class lookup at 500 x 4 wheels (one rover step, Soil built)", lookup * 1e3, "ms"),
    ]


def _rover_scenarios() -> dict[str, dict]:
    base = {"soil": "lunar-simulant", "duration_s": 60.0, "dt_s": 0.02, "output_interval_s": 0.5}
    crater = {
        **base,
        "terrain": {"type": "heightmap", "file": str(DATA / "crater.nc")},
        "start": {"x": 11.5, "y": -6.5, "heading_deg": 0.0},
        "soil_map": {
            "file": str(DATA / "crater-soil.nc"),
            "classes": {"1": "lunar-simulant", "2": "toyoura-sand"},
        },
    }
    field = {
        **crater,
        "fields": {"cohesion": {"mean": 8000.0, "std": 1000.0, "correlation_length_m": 3.0, "n_modes": 20}},
    }
    return {
        "planar Case A": {**base, "slope_deg": 10.0},
        "crater + soil map": crater,
        "crater + 20-mode field": field,
    }


def rover_rows() -> list[dict]:
    from uqmob_numpy_rover.backend import NumpyRover

    runs = int(os.environ.get("BENCH_TERRAIN_RUNS", "500"))
    rng = np.random.default_rng(2010)
    cohesion, friction = 8000.0 + 1000.0 * rng.standard_normal(runs), 37.2 + 4.65 * rng.standard_normal(runs)
    rover = NumpyRover()
    batch = rover.preferred_batch_size
    seconds: dict[str, float] = {}
    statuses: dict[str, int] = {}
    for label, scenario in _rover_scenarios().items():
        names = [p for p in rover.parameters(scenario) if p.startswith("cohesion_mode_")]
        data = {"friction_angle": ("sample", friction)}
        if names:
            modes = rng.standard_normal((runs, len(names)))
            data.update({k: ("sample", modes[:, i]) for i, k in enumerate(names)})
        else:
            data["cohesion"] = ("sample", cohesion)
        inputs = xr.Dataset(data)
        warm = {**scenario, "duration_s": 0.5}
        rover.simulate(inputs.isel(sample=slice(0, 1)), warm)  # compile, parse the maps, build the KL
        rover.simulate(inputs.isel(sample=slice(0, 32)), warm)
        t0 = time.perf_counter()
        ok = 0
        for start in range(0, runs, batch):
            out = rover.simulate(inputs.isel(sample=slice(start, start + batch)), scenario)
            ok += int((out["status"].values == "ok").sum())
        seconds[label] = time.perf_counter() - t0
        statuses[label] = ok
    rows = []
    case_a = seconds["planar Case A"]
    for label, target in (
        ("planar Case A", None),
        ("crater + soil map", 1.3),
        ("crater + 20-mode field", 1.6),
    ):
        rows.append(row(f"numpy-rover {runs}-run MC, 60 s, {label}: time", seconds[label], "s"))
        rows.append(row(f"numpy-rover {runs}-run MC, {label}: runs ok", statuses[label], "runs"))
        if target is not None:
            ratio = seconds[label] / case_a
            rows.append(row(f"{label} / planar Case A", ratio, "x", f"<= {target:g}x", ratio <= target))
    return rows


def main() -> None:
    rows = kl_rows() + interpolation_rows() + per_step_rows() + rover_rows()
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rows.append(
        row("process peak resident set (whole benchmark)", peak_rss, "MiB", "< 2048 MiB", peak_rss < 2048)
    )
    write_results(
        "terrain",
        rows,
        notes=(
            "KL: separable kernels solve two 256 x 256 1-D eigenproblems (LAPACK dsyevd) and sort the "
            "65536 products; matern-3/2 solves the dense problem on a coarse grid (at most 1200 nodes, "
            "l/6 spacing where the budget allows) and interpolates the modes bilinearly. "
            "Interpolation: Keys cubic convolution gathers the 4 x 4 neighbours once for height and "
            "gradient; the spline makes three FITPACK calls."
        ),
    )


if __name__ == "__main__":
    main()
