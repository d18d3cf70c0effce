"""Speed of terrain and random fields (area "terrain").

1. KL expansion of a 256 x 256 grid (0.25 m cells, 64 m x 64 m, correlation length 5 m, 95 % of
   the variance): target under 5 s and 1 GB for each kernel. Peak memory is the peak of Python
   allocations during the build (tracemalloc, which sees numpy's arrays and so LAPACK's work
   arrays passed from scipy), next to the process's peak resident set.
2. Heightmap interpolation throughput, 10^4 points per call (2500 samples x 4 wheels), for Keys'
   cubic convolution against scipy's RectBivariateSpline (height + gradient), side by side.
3. Per-step costs a rover batch would pay: a 20-mode field at 500 x 4 wheels, a soil-class lookup.
"""

from __future__ import annotations

import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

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


def main() -> None:
    rows = kl_rows() + interpolation_rows() + per_step_rows()
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rows.append(
        row("process peak resident set (whole benchmark)", peak_rss, "MiB", "< 1024 MiB", peak_rss < 1024)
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
