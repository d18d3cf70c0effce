"""Calibrating the paper's Case A soil on a synthetic traverse: the truth is inside the posterior's
95 % intervals in at least 18 of 20 noise draws, and friction angle is learnt far better than the prior.

Observations: numpy-rover's x, y every 2 s for 30 s at known cohesion and friction angle, plus 1 cm
Gaussian noise. The surrogate (a degree-3 PCE of the 30 observed values on 30 prior runs) is fitted once;
each noise draw gets its own chain.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.calibration.forward import fit_observed_surrogate
from uqmob.calibration.likelihood import LogPosterior
from uqmob.calibration.sampling import sample_posterior
from uqmob.designs import make_design
from uqmob.registry import load_backend
from uqmob.study import parse_study

STUDY = """
[study]
name = "calibration-coverage"
backend = "numpy-rover"
seed = 1
[scenario]
soil = "lunar-simulant"
slope_deg = 10.0
wheel_speed_rad_s = 0.3
steering_deg = 0.0
duration_s = 30.0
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
samples = 2
"""
TRUTH = {"cohesion": 8600.0, "friction_angle": 34.0}
TIMES = np.arange(2.0, 30.0 + 1e-9, 2.0)
NOISE = 0.01


def _path(backend, scenario, inputs: xr.Dataset) -> np.ndarray:
    runs = backend.simulate(inputs, scenario)
    assert set(np.asarray(runs["status"].values, dtype=str)) == {"ok"}
    at = runs[["x", "y"]].interp(time=TIMES)
    return np.concatenate([at["x"].values, at["y"].values], axis=1)  # (n, 30): x then y


@pytest.mark.slow
def test_true_soil_inside_the_posterior_interval_in_most_noise_draws() -> None:
    study = parse_study(STUDY, "coverage.toml")
    space = study.parameter_space()
    backend = load_backend("numpy-rover")
    scenario = dict(study.scenario)
    design = make_design("latin-hypercube", space, 30, seed=3)
    surrogate = fit_observed_surrogate(space, space.to_standard(design), _path(backend, scenario, design), 3)
    # the surrogate error is far below the noise: the coverage below is the posterior's, not the surrogate's
    assert np.sqrt(surrogate.loo_mse.max()) < 0.1 * NOISE
    clean = _path(backend, scenario, xr.Dataset({k: ("sample", [v]) for k, v in TRUTH.items()}))[0]
    index = np.repeat([0, 1], TIMES.size)
    inside = {name: 0 for name in TRUTH}
    friction_std = []
    repeats = 20
    for repeat in range(repeats):
        observed = clean + NOISE * np.random.default_rng(100 + repeat).standard_normal(clean.size)
        posterior = LogPosterior(
            space, surrogate, observed, index, np.array([NOISE, NOISE]), surrogate.loo_mse
        )
        # 20 autocorrelation times (16 walkers: ~300 effective draws) place a 95 % interval's ends to
        # a few hundredths of a posterior std: enough for coverage, and 2.5x cheaper than 50
        draws = sample_posterior(posterior, np.zeros(2), walkers=16, max_steps=4000, target=20, seed=repeat)
        x = space.to_physical(draws.samples.T)
        for k, name in enumerate(space.names):
            low, high = np.quantile(x[k], [0.025, 0.975])
            inside[name] += int(low <= TRUTH[name] <= high)
        friction_std.append(float(x[1].std()))
    assert all(count >= 18 for count in inside.values()), inside
    assert max(friction_std) < 0.5 * 4.65  # the prior's std: the path says much about friction angle
