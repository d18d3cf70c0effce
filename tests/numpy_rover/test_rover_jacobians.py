"""The rover's use of the terrain model's exact derivatives: which models get them, and that they agree."""

from __future__ import annotations

import numpy as np
import xarray as xr

from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.scenario import parse_scenario


def test_the_rover_uses_them_for_ishigami_and_differences_otherwise(make_system) -> None:
    system, _ = make_system({"slope_deg": 10.0}, n=2)
    assert system.jacobian_method == "analytic"
    other = NumpyRover(terrain_model="bekker-wong")
    sc = other.resolve_scenario({"slope_deg": 10.0})
    values = {k: np.full(2, p.nominal) for k, p in other.parameters(sc).items()}
    assert other.build_system(parse_scenario(sc), values, 2).jacobian_method == "finite-difference"
    forced = NumpyRover(jacobian="finite-difference")
    values = {k: np.full(2, p.nominal) for k, p in forced.parameters(sc).items()}
    assert forced.build_system(parse_scenario(sc), values, 2).jacobian_method == "finite-difference"


def test_analytic_and_difference_linearisations_agree(make_system) -> None:
    system, _ = make_system({"slope_deg": 10.0}, n=3, cohesion=[6000.0, 8000.0, 9000.0])
    state = system.initial_state()
    state.velocity[:, 0] = 0.012  # driving with slip
    state.velocity[:, 1] = -0.002
    exact = system.evaluate(state).linearisation
    system.contact.derivatives = None
    differences = system.evaluate(state).linearisation
    for got, want in ((exact.damping, differences.damping), (exact.stiffness, differences.stiffness)):
        # Forward differences are first order: steps of 1e-6 in slip and 1e-8 m in sinkage.
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4 * np.abs(want).max())


def test_a_traverse_hardly_notices_which_derivatives_it_uses() -> None:
    inputs = xr.Dataset({"cohesion": ("sample", [8000.0, 6000.0])})
    scenario = {"slope_deg": 10.0, "duration_s": 10.0, "output_interval_s": 10.0}
    exact = NumpyRover().simulate(inputs, scenario).isel(time=-1)
    differences = NumpyRover(jacobian="finite-difference").simulate(inputs, scenario).isel(time=-1)
    moved = np.hypot(exact["x"] - differences["x"], exact["y"] - differences["y"])
    assert float(moved.max()) < 1e-8  # m (1e-9 m after the paper's 60 s); it drifted centimetres downhill
    assert float(-exact["y"].max()) > 0.05
