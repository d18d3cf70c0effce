"""Speed of the wheel-soil model (area "terramechanics").

1. 10^5 wheel-state force evaluations with the default model (8 graded Gauss-Legendre nodes per side,
   numba kernel): target <= 0.2 s; and the same with the numpy reference engine.
2. The rover's per-step call: 500 samples x 4 wheels = 2000 states (performance.md measured
   2.7 ms for plain numpy and 0.8 ms for a numba prange probe).
3. Per-evaluation speed against the scipy.integrate.quad reference: target >= 100x.
4. For reference: the graded Gauss-Legendre error against quad on the paper soils and at a
   sinkage exponent of 0.3, a 10^4-wheel sinkage solve, and the cost of the range check a soil
   runs once when it is built (the forces themselves do not re-check the soil).

The wheel states mix both paper soils, slip 0..0.9, slip angle +-30 deg, sinkage 0..12 mm, and
per-sample uncertain cohesion and friction angle (Table I), as the rover's batches do.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import best_time, row, write_results

from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.reference import quad_forces
from uqmob_terramechanics.sinkage import sinkage_for_load
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL

SOIL_SPREAD = {"lunar-simulant": (8000.0, 1000.0, 37.2, 4.65), "toyoura-sand": (80.0, 10.0, 38.0, 2.38)}


def batch(soil_name: str, n_samples: int, seed: int = 0):
    """A rover-like batch: n_samples x 4 wheel states and per-sample uncertain soil."""
    rng = np.random.default_rng(seed)
    c_mean, c_std, phi_mean, phi_std = SOIL_SPREAD[soil_name]
    soil = get_soil(soil_name).replace(
        cohesion=np.abs(rng.normal(c_mean, c_std, (n_samples, 1))),
        friction_angle=rng.normal(phi_mean, phi_std, (n_samples, 1)),
    )
    shape = (n_samples, 4)
    state = WheelState(
        rng.uniform(0.0, 0.012, shape), rng.uniform(0.0, 0.9, shape), np.deg2rad(rng.uniform(-30, 30, shape))
    )
    return state, soil


def per_call(model: IshigamiWheelModel, n_samples: int, repeat: int) -> float:
    """Best time of one call on each soil, averaged over the two soils [s]."""
    times = []
    for soil_name in SOIL_SPREAD:
        state, soil = batch(soil_name, n_samples)
        model.forces(state, soil, PAPER_WHEEL)  # compile / warm caches
        times.append(best_time(lambda st=state, so=soil: model.forces(st, so, PAPER_WHEEL), repeat=repeat))
    return float(np.mean(times))


def quad_per_evaluation(n_states: int = 12, exponent: float | None = None) -> tuple[float, float]:
    """Seconds per wheel state of the quad reference, and the GL max relative error there."""
    seconds, worst = [], 0.0
    for soil_name in SOIL_SPREAD:
        state, soil = batch(soil_name, n_states // 4, seed=1)
        if exponent is not None:
            soil = soil.replace(sinkage_exponent=exponent)
        seconds.append(
            best_time(lambda st=state, so=soil: quad_forces(st, so, PAPER_WHEEL, epsrel=1e-8), repeat=1)
            / n_states
        )
        ref = quad_forces(state, soil, PAPER_WHEEL, epsrel=1e-10)
        fast = IshigamiWheelModel().forces(state, soil, PAPER_WHEEL)
        scale = np.sqrt(ref.fx**2 + ref.fy**2 + ref.fz**2)
        for name in ("fx", "fy", "fz"):
            worst = max(worst, float(np.max(np.abs(getattr(fast, name) - getattr(ref, name)) / scale)))
    return float(np.mean(seconds)), worst


def main() -> None:
    rows = []
    fast, numpy_engine = IshigamiWheelModel(), IshigamiWheelModel(engine="numpy")
    t_1e5 = per_call(fast, 25_000, repeat=5)
    rows.append(row("10^5 wheel-state forces, numba, 8+8 nodes", t_1e5, "s", "<= 0.2", t_1e5 <= 0.2))
    t_1e5_np = per_call(numpy_engine, 25_000, repeat=3)
    rows.append(row("10^5 wheel-state forces, numpy reference engine", t_1e5_np, "s"))
    t_step = per_call(IshigamiWheelModel(parallel_min_states=10**9), 500, repeat=50)
    rows.append(row("rover step: 2000 wheel states, numba, one thread", t_step * 1e3, "ms", "(0.8 probe)"))
    t_step_par = per_call(fast, 500, repeat=50)
    rows.append(
        row("rover step: 2000 wheel states, numba (default: the thread pool)", t_step_par * 1e3, "ms")
    )
    t_serial = per_call(IshigamiWheelModel(parallel_min_states=10**9), 25_000, repeat=3)
    rows.append(row("10^5 wheel-state forces, numba, one thread", t_serial, "s"))
    t_step_np = per_call(numpy_engine, 500, repeat=20)
    rows.append(row("rover step: 2000 wheel states, numpy", t_step_np * 1e3, "ms", "(2.7 probe)"))
    t_quad, gl_error = quad_per_evaluation()
    speedup = t_quad / (t_1e5 / 1e5)
    rows.append(row("quad reference, per wheel state", t_quad * 1e3, "ms"))
    rows.append(row("speed-up per evaluation, numba vs quad", speedup, "x", ">= 100", speedup >= 100))
    rows.append(
        row(
            "graded GL (8+8 nodes) max error vs quad, relative to |F|",
            gl_error,
            "1",
            "<= 1e-3",
            gl_error <= 1e-3,
        )
    )
    _, gl_error_low_n = quad_per_evaluation(exponent=0.3)
    rows.append(
        row(
            "graded GL (8+8 nodes) max error vs quad at sinkage exponent n = 0.3",
            gl_error_low_n,
            "1",
            "<= 1e-3",
            gl_error_low_n <= 1e-3,
        )
    )
    _, big_soil = batch("lunar-simulant", 100_000)
    per_sample = {f: np.full((100_000, 1), getattr(big_soil, f)) for f in ("k_c", "k_phi", "density")}
    t_check = best_time(lambda: big_soil.replace(**per_sample), repeat=5)
    rows.append(row("soil range check at build: 5 array fields of 10^5 samples", t_check * 1e3, "ms"))
    rng = np.random.default_rng(2)
    loads = rng.uniform(1.0, 60.0, 10_000)
    slips = rng.uniform(0.0, 0.9, 10_000)
    for soil_name in SOIL_SPREAD:
        soil = get_soil(soil_name)
        t_sink = best_time(lambda so=soil: sinkage_for_load(loads, so, PAPER_WHEEL, slip_ratio=slips), 2)
        rows.append(row(f"sinkage solve F_z(h) = W, 10^4 wheels, {soil_name}", t_sink, "s"))
    threads = os.environ.get("NUMBA_NUM_THREADS", str(os.cpu_count()))
    load = os.getloadavg()[0]
    notes = (
        f"numba threads: {threads}; 1-min load average at the end {load:.1f} on {os.cpu_count()} cores. "
        "Timings are wall-clock best-of-N on a shared machine; "
        "the 10^5 and 2000-state rows average the two paper soils (Toyoura sand's n = 1.7 costs one "
        "power per node pair, the lunar simulant's n = 1 none)."
    )
    write_results("terramechanics", rows, notes)


if __name__ == "__main__":
    main()
