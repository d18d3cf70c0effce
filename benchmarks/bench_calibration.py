"""Calibration speed: the Case A calibration (surrogate with refinement + MCMC to 50 autocorrelation
times) against the same chain on the true batched model, side by side in one run.

Target (issue: Bayesian calibration): the surrogate calibration in under 90 s on this machine.
The true-model chain is given a fixed budget (``TRUE_MODEL_STEPS`` steps of 16 walkers, one numpy-rover
batch of 16 per step) and its time per step scaled to the surrogate chain's length for the ratio; its
posterior means are compared with the surrogate's, in posterior standard deviations.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import row, write_results

import uqmob
from uqmob.calibration import calibrate, read_observations
from uqmob.calibration.likelihood import LogPosterior
from uqmob.calibration.sampling import sample_posterior
from uqmob.registry import load_backend

ROOT = Path(__file__).parent.parent
TRUE_MODEL_STEPS = 300  # ~0.15 s per step of 16 walkers (two 8-sample batches of 30 s): 1500 took > 10 min


def main() -> None:
    study = uqmob.load_study(ROOT / "studies" / "calibrate-case-a.toml")
    observations = read_observations(ROOT / "studies" / "data" / "calibration" / "case-a-observed.csv")
    backend = load_backend(study.backend, dict(study.backend_options))
    if hasattr(backend, "warm_up"):
        backend.warm_up(dict(study.scenario))  # numba compiles outside both timings
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        result = calibrate(study, observations, out=Path(folder) / "cal")
        surrogate_s = time.perf_counter() - t0
    diagnostics = result.summary["diagnostics"]
    space = study.parameter_space()
    scenario = dict(study.scenario)
    times = observations.data["time"].values

    def true_model(xi: np.ndarray) -> np.ndarray:
        runs = backend.simulate(space.to_dataset(np.atleast_2d(xi).T), scenario)
        return observations.model_values(runs)

    observed = observations.values
    index = np.array([list(observations.outputs).index(n) for n in observations.output_of_each])
    posterior = LogPosterior(
        space, true_model, observed, index, np.array([0.01, 0.01]), np.zeros(observed.size)
    )
    t0 = time.perf_counter()
    draws = sample_posterior(
        posterior, np.zeros(2), walkers=16, max_steps=TRUE_MODEL_STEPS, target=50, seed=9
    )
    true_s = time.perf_counter() - t0
    per_step = true_s / draws.diagnostics["steps"]
    scaled = per_step * diagnostics["steps"] * diagnostics["walkers"] / 16
    x = space.to_physical(draws.samples.T)
    shift = [
        abs(float(x[k].mean()) - result.summary["parameters"][n]["mean"])
        / result.summary["parameters"][n]["std"]
        for k, n in enumerate(space.names)
    ]
    rows = [
        row(
            "Case A calibration on the surrogate (92 runs, refinement, 2 chains)",
            surrogate_s,
            "s",
            "< 90 s",
            surrogate_s < 90,
        ),
        row(f"true-model chain, {draws.diagnostics['steps']} steps x 16 walkers", true_s, "s"),
        row("true-model chain scaled to the surrogate chain's length", scaled, "s"),
        row("ratio true-model / surrogate calibration", scaled / surrogate_s, "x"),
        row(
            "largest |mean difference| surrogate vs true model",
            max(shift),
            "post. std",
            "< 0.1",
            max(shift) < 0.1,
        ),
    ]
    check = diagnostics["surrogate"].get("check_max_error_noise_std", float("nan"))
    tau = ", ".join(f"{t:.0f}" for t in diagnostics["autocorrelation_time"])
    notes = (
        f"Surrogate chain: {diagnostics['steps']} steps x {diagnostics['walkers']} walkers, "
        f"tau = {tau} steps; surrogate check at posterior draws: max error {check:.2g} "
        f"noise std. True-model chain converged: {draws.diagnostics['converged']} "
        f"(ESS {', '.join(f'{e:.0f}' for e in draws.diagnostics['effective_sample_size'])}). "
        f"Observation times {times.min():g}-{times.max():g} s."
    )
    write_results("calibration", rows, notes)


if __name__ == "__main__":
    main()
