"""Speed and memory of the batched numpy rover (area "numpy_rover").

1. The paper's Monte Carlo of Case A: 500 samples of cohesion ~ N(8000 Pa, 1000) and friction
   angle ~ N(37.2 deg, 4.65) (Table I), 10 deg side slope, wheels at 0.3 rad/s, a 60 s traverse at
   the default step: one batched ``simulate`` call. Targets: <= 30 s wall, peak memory <= 2 GB.
   Its CPU time (``time.process_time``) is reported too: on this shared machine the wall time
   depends on what else runs, the CPU time much less. For comparison, the same run with the
   readable numpy engine (``engine="numpy"``, the reference the compiled kernels are tested
   against), with that engine and forward-difference Jacobians (the code before the compiled
   engine and the exact derivatives) and with the Jacobians refreshed every second step
   (``jacobian_interval=2``, which moves the final position by about 0.8 mm, docs/rover.md).
2. Steps per second (integration steps x samples per second of wall time), batched and one sample
   at a time, and their ratio (target >= 30x) on equal resources: the batch on one thread
   (``NUMBA_NUM_THREADS=1``) against samples run one by one, also on one thread. The one-sample
   rate is measured on the same 60 s traverse, a few samples run one by one with the same
   (default, compiled) engine, which is how a non-batched backend would run them: a step of one
   sample costs the fixed per-call overheads of the kernels and of the terrain model's plug-in
   call. Reported too: the ratio in CPU time, and the default batch on numba's two threads against
   one-by-one on one (information only: one-by-one runs could use the second core as well, as two
   processes).

Peak memory is the process's peak resident set size (``ru_maxrss``), measured in a fresh process
that imports uqmob and runs only the Monte Carlo, so it includes the interpreter and the imports.

Usage: ``python benchmarks/bench_numpy_rover.py``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from _common import row, write_results

from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.kernels import PARALLEL_MIN_SAMPLES

N_SAMPLES = 500
# A fixed step (the one dt_s = "auto" chooses for this study): the kernels' speed, not the step search.
SCENARIO = {
    "soil": "lunar-simulant",
    "slope_deg": 10.0,
    "wheel_speed_rad_s": 0.3,
    "duration_s": 60.0,
    "dt_s": 0.02,
}


def lunar_inputs(n: int, seed: int = 2026) -> xr.Dataset:
    """Table I, Case A: independent normal cohesion and friction angle."""
    rng = np.random.default_rng(seed)
    return xr.Dataset(
        {
            "cohesion": ("sample", rng.normal(8000.0, 1000.0, n), {"units": "Pa"}),
            "friction_angle": ("sample", rng.normal(37.2, 4.65, n), {"units": "deg"}),
        },
        coords={"sample": np.arange(n)},
    )


def monte_carlo(
    jacobian_interval: int = 1, engine: str = "numba", jacobian: str = "analytic"
) -> dict[str, float]:
    """Run the 500-sample Monte Carlo once; wall and CPU time, peak RSS and a summary of the result."""
    rover = NumpyRover(jacobian_interval=jacobian_interval, engine=engine, jacobian=jacobian)
    inputs = lunar_inputs(N_SAMPLES)
    warm_up = {**SCENARIO, "duration_s": 0.1, "output_interval_s": 0.1}  # compile the kernels first
    rover.simulate(inputs.isel(sample=slice(0, 2 * PARALLEL_MIN_SAMPLES)), warm_up)
    start, cpu = time.perf_counter(), time.process_time()
    out = rover.simulate(inputs, SCENARIO)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    ok = out["status"].values == "ok"
    final = out.isel(time=-1)
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "steps": SCENARIO["duration_s"] / rover.resolve_scenario(SCENARIO)["dt_s"],
        "ok": float(ok.sum()),
        "x_mean": float(final["x"].values[ok].mean()),
        "y_mean": float(final["y"].values[ok].mean()),
        "y_std": float(final["y"].values[ok].std()),
        "slip_ratio_fl": float(final["slip_ratio"].sel(wheel="front_left").values[ok].mean()),
        "slip_angle_fl": float(final["slip_angle"].sel(wheel="front_left").values[ok].mean()),
        "roll": float(final["roll"].values[ok].mean()),
        "yaw": float(final["yaw"].values[ok].mean()),
    }


def one_by_one_rate(n: int = 3) -> tuple[float, float]:
    """Sample-steps per second of wall and of CPU time when each sample is its own simulation."""
    rover = NumpyRover()
    inputs = lunar_inputs(n, seed=7)
    rover.simulate(inputs.isel(sample=[0]), {**SCENARIO, "duration_s": 0.1, "output_interval_s": 0.1})
    steps = SCENARIO["duration_s"] / rover.resolve_scenario(SCENARIO)["dt_s"]
    start, cpu = time.perf_counter(), time.process_time()
    for i in range(n):
        rover.simulate(inputs.isel(sample=[i]), SCENARIO)
    return n * steps / (time.perf_counter() - start), n * steps / (time.process_time() - cpu)


def _fresh_monte_carlo(
    jacobian_interval: int, engine: str = "numba", jacobian: str = "analytic", threads: int | None = None
) -> dict[str, float]:
    """The Monte Carlo in a fresh process, so that the peak memory is its alone (``threads``: numba's)."""
    command = [sys.executable, __file__, "--monte-carlo-only", str(jacobian_interval), engine, jacobian]
    env = {**os.environ, **({} if threads is None else {"NUMBA_NUM_THREADS": str(threads)})}
    done = subprocess.run(command, capture_output=True, text=True, check=True, env=env)
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def main() -> None:
    if "--monte-carlo-only" in sys.argv:
        print(json.dumps(monte_carlo(int(sys.argv[-3]), sys.argv[-2], sys.argv[-1])))
        return
    load_start = os.getloadavg()[0]
    mc, mc_reuse, mc_numpy = _fresh_monte_carlo(1), _fresh_monte_carlo(2), _fresh_monte_carlo(1, "numpy")
    mc_before = _fresh_monte_carlo(1, "numpy", "finite-difference")
    mc_one_thread = _fresh_monte_carlo(1, threads=1)
    load = os.getloadavg()[0]
    batched = N_SAMPLES * mc["steps"] / mc["wall_s"]
    single, single_cpu = one_by_one_rate()
    ratio = batched / single
    ratio_cpu = (N_SAMPLES * mc["steps"] / mc["cpu_s"]) / single_cpu
    ratio_one_core = (N_SAMPLES * mc["steps"] / mc_one_thread["wall_s"]) / single
    wall, rss = mc["wall_s"], mc["peak_rss_mb"]
    rows = [
        row("500-sample Monte Carlo, 60 s traverse (paper Case A)", wall, "s", "<= 30", wall <= 30),
        row("CPU time of that run (process_time)", mc["cpu_s"], "s", "", None),
        row("peak memory of that run (process RSS)", rss, "MB", "<= 2048", rss <= 2048),
        row("batched throughput (sample-steps per second)", batched, "1/s", "", None),
        row("one sample at a time (sample-steps per second)", single, "1/s", "", None),
        row("batched / one-by-one, both on one thread", ratio_one_core, "x", ">= 30", ratio_one_core >= 30),
        row("batched / one-by-one throughput, in CPU time", ratio_cpu, "x", "", None),
        row("batched on 2 threads / one-by-one on 1, wall time (not like for like)", ratio, "x", "", None),
        row("same Monte Carlo on one thread (NUMBA_NUM_THREADS=1)", mc_one_thread["wall_s"], "s", "", None),
        row("same Monte Carlo, jacobian_interval=2 (not the default)", mc_reuse["wall_s"], "s", "", None),
        row("same Monte Carlo, engine='numpy' (the reference)", mc_numpy["wall_s"], "s", "", None),
        row("CPU time of the engine='numpy' run", mc_numpy["cpu_s"], "s", "", None),
        row("same, engine='numpy', jacobian='finite-difference' (the code before)", mc_before["wall_s"], "s"),
        row("CPU time of that run", mc_before["cpu_s"], "s", "", None),
    ]
    moved = math.hypot(mc["x_mean"] - mc_numpy["x_mean"], mc["y_mean"] - mc_numpy["y_mean"])
    moved_before = math.hypot(mc["x_mean"] - mc_before["x_mean"], mc["y_mean"] - mc_before["y_mean"])
    notes = (
        f"{int(mc['ok'])}/{N_SAMPLES} samples ok; at 60 s (mean over samples): y = {mc['y_mean']:.3f} m "
        f"(sd {mc['y_std']:.3f}), front-left slip ratio {mc['slip_ratio_fl']:.3f}, slip angle "
        f"{mc['slip_angle_fl']:.1f} deg, roll {mc['roll']:.2f} deg, yaw {mc['yaw']:.2f} deg. "
        f"{int(mc['steps'])} steps of {SCENARIO['duration_s'] / mc['steps']:g} s on "
        f"{numba.get_num_threads()} numba threads (the batch's samples split between them; one "
        "sample at a time runs in one thread). "
        f"The numpy engine's mean "
        f"final position differs by {moved:.1e} m, that of the code before (numpy, finite differences) "
        f"by {moved_before:.1e} m. Load average (1 min) {load_start:.1f} at the start and "
        f"{load:.1f} at the end on {os.cpu_count()} cores (other jobs share the machine; wall times "
        "scale with it, CPU times much less)."
    )
    write_results("numpy_rover", rows, notes)


if __name__ == "__main__":
    main()
