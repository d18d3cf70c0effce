"""Speed of the PyBullet rover backend (area "bullet_rover").

1. One 60 s traverse of the paper's scenario (lunar simulant, 10 deg side slope, one sample, default
   2 ms Bullet step): target <= 20 s wall. Also per Bullet step, and the share spent in the terrain
   model's ``forces`` call (the plug-in, not Bullet, is the cost: see docs/backends.md).
2. Throughput on 2 cores: 8 samples of a 10 s traverse through uqmob's process executor with 2
   workers against the serial executor (best of 2, workers started first): target >= 1.7x.

Usage: ``python benchmarks/bench_bullet_rover.py``.
"""

from __future__ import annotations

import functools
import os
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from _common import row, write_results

from uqmob.executors import make_executor
from uqmob_bullet_rover.backend import BulletRover

SCENARIO = {"soil": "lunar-simulant", "slope_deg": 10.0, "duration_s": 60.0}
SHORT = {**SCENARIO, "duration_s": 10.0}
WARM = {**SCENARIO, "duration_s": 0.5}


def one_sample(cohesion: float = 8000.0, sample: int = 0) -> xr.Dataset:
    return xr.Dataset({"cohesion": ("sample", [cohesion])}, coords={"sample": [sample]})


def timed_traverse(backend: BulletRover) -> tuple[float, float]:
    """Wall time of one 60 s traverse, and the time inside the terrain model's forces() during it."""
    model = backend.model
    spent = [0.0]
    forces = model.forces

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        try:
            return forces(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t0

    model.forces = counted  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        out = backend.simulate(one_sample(), SCENARIO)
        wall = time.perf_counter() - t0
    finally:
        del model.forces
    assert out["status"].values[0] == "ok", out["status"].values
    return wall, spent[0]


def run_one(inputs: xr.Dataset, scenario: dict) -> tuple[str, float]:
    """Simulate one batch; its status and the CPU seconds this process spent on it."""
    cpu = time.process_time()
    out = BulletRover().simulate(inputs, scenario)
    return str(out["status"].values[0]), time.process_time() - cpu


def throughput(kind: str, workers: int, batches: list[xr.Dataset], repeat: int = 2) -> tuple[float, float]:
    """Best samples per second of ``batches`` (one sample each) through a uqmob executor, and the
    mean CPU seconds per sample inside the workers."""
    best, cpu = 0.0, 0.0
    with make_executor(kind, workers) as ex:
        # Start every worker (imports, compiled-kernel cache, Bullet client) before the clock.
        list(ex.map(functools.partial(run_one, scenario=WARM), batches))
        for _ in range(repeat):
            t0 = time.perf_counter()
            results = [r for _, r in ex.map(functools.partial(run_one, scenario=SHORT), batches)]
            rate = len(batches) / (time.perf_counter() - t0)
            if rate > best:
                best, cpu = rate, float(np.mean([c for _, c in results]))
            statuses = [st for st, _ in results]
            assert statuses == ["ok"] * len(batches), statuses
    return best, cpu


def main() -> None:
    backend = BulletRover()
    backend.simulate(one_sample(), WARM)  # compile, connect, warm caches
    wall, in_model = timed_traverse(backend)
    steps = round(SCENARIO["duration_s"] / backend.max_step_s)
    batches = [one_sample(c, i) for i, c in enumerate(np.linspace(7000.0, 9000.0, 8))]
    serial, serial_cpu = throughput("serial", 1, batches)
    parallel, worker_cpu = throughput("process", 2, batches)
    speedup = parallel / serial
    rows = [
        row("one 60 s traverse (lunar simulant, 10 deg, 2 ms step)", wall, "s", "<= 20", wall <= 20.0),
        row("per Bullet step (read, soil model, apply, step)", wall / steps * 1e6, "us"),
        row("share of the step in the terrain model's forces()", 100.0 * in_model / wall, "%"),
        row("serial throughput, 10 s traverses", serial, "1/s"),
        row("process executor, 2 workers, 10 s traverses", parallel, "1/s"),
        row("process speed-up on 2 cores", speedup, "x", ">= 1.7", speedup >= 1.7),
        row("CPU per 10 s traverse, serial", serial_cpu, "s"),
        row("CPU per 10 s traverse, in a worker", worker_cpu, "s"),
    ]
    load = os.getloadavg()[0]
    notes = (
        f"Load average {load:.1f} on {os.cpu_count()} cores at the end of the run. On a shared, "
        "saturated machine with Linux autogroup scheduling, a session's processes share one CPU "
        "share, so two workers cannot get more CPU than one serial process: compare the CPU per "
        "traverse in a worker with the serial one (no per-sample overhead) to see what 2 free cores "
        "give. The terrain model's forces() call for 4 wheels is dominated by its Python-side "
        "argument handling, not its compiled kernel; see docs/backends.md (the two rover backends)."
    )
    write_results("bullet_rover", rows, notes)


if __name__ == "__main__":
    main()
