"""Benchmarks of the study runner: what the store and the executors cost on top of the backend.

- runner overhead per batch: a 2000-run Ishigami study through ``run_study`` (design, cache
  write and read, fit, method file; no report) against one ``backend.simulate`` call on the same
  design, divided by the number of batches;
- a fully cached re-run of the same study (every run reused);
- the demo-sized numpy-rover study serial (one thread, and numba's threads) and on 2 local processes
  (information: numpy-rover parallelises inside its large batches, see the notes);
- issue 14's one-sample-at-a-time case, side by side in one run: bullet-rover, order-2 PCE (12 runs,
  10 s traverse) serial, on 2 local processes and on a Dask cluster of 2 workers started outside
  uqmob (``--scheduler``); target: both parallel ones at least 1.6x faster than serial, with
  results identical to serial's.

Run: ``.venv/bin/python benchmarks/bench_runner.py``.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numba

sys.path.insert(0, str(Path(__file__).parent))

from _common import row, write_results

from uqmob.executors import make_executor
from uqmob.runner import default_batch_size, run_study
from uqmob.study import parse_study

PARAMS = "".join(
    f'\n[parameters.{n}]\ndistribution = "uniform"\nlower = -3.14159\nupper = 3.14159\n'
    for n in ("x1", "x2", "x3")
)
ISHIGAMI = f"""
[study]
name = "bench"
backend = "ishigami"
seed = 1
[scenario]
n_time = 50
{PARAMS}
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 2000
"""

ROVER = """
[study]
name = "bench-rover"
backend = "numpy-rover"
seed = 3
[scenario]
soil = "lunar-simulant"
slope_deg = 10.0
duration_s = 20.0
[parameters.cohesion]
distribution = "normal"
mean = 8000.0
std = 1000.0
[parameters.friction_angle]
distribution = "normal"
mean = 37.2
std = 4.65
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 256
"""


BULLET = """
[study]
name = "bench-bullet"
backend = "bullet-rover"
seed = 42
[scenario]
soil = "toyoura-sand"
slope_deg = 10.0
wheel_speed_rad_s = 0.3
steering_deg = 0.0
duration_s = 10.0
[parameters.cohesion]
distribution = "normal"
mean = 80.0
std = 10.0
[parameters.friction_angle]
distribution = "normal"
mean = 38.0
std = 2.38
[[methods]]
name = "srsm"
kind = "pce"
order = 2
"""


def probes_on_workers_class() -> type:
    """bullet-rover with the warm-up change proposed for the rover backends (see the notes).

    ``RoverBackend.warm_up`` would accept the runner's ``simulate_many`` and run the step search's
    probes through it, the start step and its half in one call; emulated here without touching the
    backend: while this warm-up runs, a multi-sample ``simulate`` (a probe batch; the compile run
    is one sample) goes to ``simulate_many``, the first one together with its half step.
    """
    from uqmob.contract import SAMPLE
    from uqmob_bullet_rover.backend import BulletRover

    class ProbesOnWorkers(BulletRover):
        name = "bullet-rover-probes-on-workers"

        def warm_up(self, scenario=None, inputs=None, simulate_many=None):
            self._many, self._ahead, self._first = simulate_many, {}, True
            try:
                return super().warm_up(scenario, inputs)
            finally:
                self._many, self._ahead = None, {}

        def simulate(self, inputs, scenario):
            many = getattr(self, "_many", None)
            if many is None or inputs.sizes[SAMPLE] < 2:
                return super().simulate(inputs, scenario)
            dt = scenario["dt_s"]
            if dt in self._ahead:
                return self._ahead.pop(dt)
            if self._first:  # the search always runs the start step and its half: both at once
                self._first = False
                here, self._ahead[dt / 2] = many([(inputs, scenario), (inputs, {**scenario, "dt_s": dt / 2})])
                return here
            return many([(inputs, scenario)])[0]

    return ProbesOnWorkers


def bullet_side_by_side() -> list[dict]:
    """Serial, 2 processes and an external 2-worker Dask cluster on the 12-run bullet-rover PCE."""
    import logging
    import os

    from distributed import LocalCluster

    from uqmob.registry import register_backend, unregister_backend

    study = parse_study(BULLET, "bench-bullet.toml")
    hooked_class = probes_on_workers_class()
    register_backend(hooked_class)
    hooked = parse_study(BULLET.replace('"bullet-rover"', f'"{hooked_class.name}"'), "bench-hooked.toml")
    times: dict[str, float] = {}
    method_times: dict[str, float] = {}
    finals: dict[str, list[float]] = {}
    run_times: dict[str, float] = {}
    load: dict[str, float] = {}

    def run(label, kind, workers=None, scheduler=None, the_study=study, batch_size=None) -> None:
        out = Path(tempfile.mkdtemp())
        try:
            load[label] = os.getloadavg()[0]
            with make_executor(kind, workers, scheduler) as executor:  # processes start in the warm-up
                t0 = time.perf_counter()
                result = run_study(the_study, out, executor, report=False, batch_size=batch_size)
                times[label] = time.perf_counter() - t0
            # the method's own time: its runs and fit, without the one-off warm-up (the backend's
            # compiling and, for dt_s = "auto", its step search in the main process; the workers
            # start, build and compile the backend meanwhile), as Table III
            method_times[label] = result.methods["srsm"].wall_time_s
            run_times[label] = float(result.methods["srsm"].runs["compute_time_s"].sum())
            finals[label] = result.methods["srsm"].runs["x"].isel(time=-1).values.tolist()
        finally:
            shutil.rmtree(out)

    try:
        run("serial", "serial")
        run("process", "process", 2)
        run("process, hooked", "process", 2, the_study=hooked)
        run("process, batches of 6", "process", 2, batch_size=6)
        with LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster:  # started outside uqmob, as a user's cluster would be
            run("dask", "dask", scheduler=cluster.scheduler_address)
            run("dask, batches of 6", "dask", scheduler=cluster.scheduler_address, batch_size=6)
        with LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster:  # a fresh cluster: its workers have not run bullet-rover yet
            run("dask, hooked", "dask", scheduler=cluster.scheduler_address, the_study=hooked)
    finally:
        unregister_backend(hooked_class.name)
    identical = all(final == finals["serial"] for final in finals.values())
    rows = [
        row("bullet-rover PCE 12 runs x 10 s, serial, whole run_study", times["serial"], "s"),
        row("bullet-rover PCE 12 runs x 10 s, serial, the method's time", method_times["serial"], "s"),
    ]
    for label, what in (("process", "2 processes"), ("dask", "external Dask cluster, 2 workers")):
        speedup = method_times["serial"] / method_times[label]
        rows.append(
            row(
                f"bullet-rover PCE 12 runs, {what}: method-time speed-up vs serial",
                speedup,
                "x",
                ">= 1.6",
                speedup >= 1.6,
            )
        )
        rows.append(
            row(
                f"bullet-rover PCE 12 runs, {what}: workers busy in the method's time "
                "(summed run time / (2 x method time); load-robust)",
                run_times[label] / (2.0 * method_times[label]),
                "1",
            )
        )
        rows.append(
            row(
                f"bullet-rover PCE 12 runs, {what}: whole run_study speed-up (step search serial)",
                times["serial"] / times[label],
                "x",
            )
        )
        rows.append(
            row(
                f"bullet-rover PCE 12 runs, {what}: whole speed-up, step search's probes on the workers "
                "(proposed backend hook)",
                times["serial"] / times[f"{label}, hooked"],
                "x",
            )
        )
        rows.append(
            row(
                f"bullet-rover PCE 12 runs, {what}: method time, batches of 6 runs / batches of 1",
                method_times[f"{label}, batches of 6"] / method_times[label],
                "x",
            )
        )
    rows.append(
        row(
            "bullet-rover PCE 12 runs: final x identical on every executor, batch size and warm-up",
            float(identical),
            "1",
            "1",
            identical,
        )
    )
    rows.append(row("load average (1 min) before the bullet-rover runs, highest", max(load.values()), "1"))
    return rows


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    warnings.simplefilter("ignore", RuntimeWarning)
    rows = []
    study = parse_study(ISHIGAMI, "bench.toml")
    method = study.make_methods()["mc"]
    design = method.design(study.seed)
    backend = study.make_backend()
    direct = min(timed(lambda: backend.simulate(design, dict(study.scenario))) for _ in range(3))
    batches = -(-2000 // default_batch_size(2000))
    out = Path(tempfile.mkdtemp())
    try:
        first = timed(lambda: run_study(study, out, report=False))
        again = timed(lambda: run_study(study, out, report=False))
    finally:
        shutil.rmtree(out)
    per_batch = (first - direct) / batches
    rows.append(
        row(
            "runner cost per batch, fit and files included (Ishigami, 2000 runs, 32 batches)",
            per_batch * 1e3,
            "ms",
            "< 100",
            per_batch < 0.1,
        )
    )
    rows.append(
        row("fully cached re-run of 2000 runs (fit and store included)", again, "s", "< 3", again < 3.0)
    )

    rover = parse_study(ROVER, "bench-rover.toml")
    times = {}
    threads = numba.get_num_threads()
    # serial-1: one core, as each of the process workers has; serial: the batch on numba's threads.
    for label, kind, workers, serial_threads in (
        ("serial-1", "serial", 1, 1),
        ("serial", "serial", 1, threads),
        ("process", "process", 2, threads),
    ):
        out = Path(tempfile.mkdtemp())
        numba.set_num_threads(serial_threads)
        try:
            with make_executor(kind, workers) as executor:
                times[label] = timed(
                    lambda executor=executor, out=out: run_study(rover, out, executor, report=False)
                )
        finally:
            numba.set_num_threads(threads)
            shutil.rmtree(out)
    speedup = times["serial-1"] / times["process"]
    rows.append(row("numpy-rover 256 runs x 20 s, serial on one thread", times["serial-1"], "s"))
    rows.append(row("numpy-rover 256 runs x 20 s, 2 processes vs that: speed-up", speedup, "x"))
    rows.append(row(f"numpy-rover 256 runs x 20 s, serial on {threads} numba threads", times["serial"], "s"))
    rows.append(row("2 processes vs serial on numba's threads", times["serial"] / times["process"], "x"))
    rows.extend(bullet_side_by_side())
    write_results(
        "runner",
        rows,
        notes=(
            "Overhead = (run_study - one direct simulate call) / batches: cache files (classic netCDF), "
            "gather, fit and the method file (netCDF4). The process speed-up includes starting the "
            "workers (each runs numba on one thread). numpy-rover parallelises inside a batch (numba's "
            "threads) and asks for batches of up to 256 runs (preferred_batch_size), so these 256 runs "
            "are one batch and a second process has nothing to take: use the serial executor for it. "
            "The process executor's speed-up is measured where it matters, on bullet-rover (one sample "
            "at a time): its 12-run PCE runs one run per batch (preferred_batch_size = 1), serial, on 2 "
            "local processes and on an external 2-worker Dask cluster side by side in this run. The "
            "target is judged on the method's own time (its runs and fit, as Table III). Before it "
            "starts, the runner's warm-up (uqmob.design_runs) starts the workers, which import, build "
            "and compile bullet-rover (one sample of its example scenario) while the main process runs "
            "the backend's warm-up -- the step search of dt_s = 'auto', five probes at two steps, one "
            "after another in the main process -- so the method time holds only real runs. The "
            "whole-run rows include that warm-up; the 'proposed backend hook' rows run it with "
            "bullet-rover subclassed here to pass "
            "its probes to the runner's simulate_many (the start step and its half at once), as the "
            "change proposed for RoverBackend.warm_up would. 'Batches of 6 / batches of 1' compares "
            "the method time with --batch-size 6 to the default (above 1: batches of one are faster). "
            "The ratios need a quiet machine: with Linux autogroup scheduling, the processes of one "
            "session share one CPU share, so on a loaded machine two workers get no more CPU than one. "
            "'Workers busy' does not depend on that much: the runs' summed wall time over twice the "
            "method's time, near 1 when no worker waits or starts up during the method (the speed-up "
            "is then about 2 x busy x serial run time / parallel run time)."
        ),
    )


if __name__ == "__main__":
    main()
