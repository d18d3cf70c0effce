"""Same scenario and parameters on both rover backends: the same traverse, within stated tolerances.

The two backends share the vehicle, the wheel-soil evaluation and the outputs; they differ in the
dynamics (Bullet's multibody with velocity-motor constraints and explicit wheel forces at 2 ms
steps, against numpy-rover's rigid body with ideal wheel speeds and a linearly implicit step of
20 ms by default). Tolerances: 2 cm of final position and 0.03 of mean slip ratio (issue 7), 2 deg
of attitude. Measured at the default scenario: 2 mm / 0.001 on the lunar simulant, 15 mm / 0.009
and 1 deg of yaw on Toyoura sand; nearly all of it is numpy-rover's 20 ms step error: both
backends converge to the same traverse (within 0.03 mm at 2 ms steps, see docs/backends.md).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.backend import NumpyRover


@pytest.mark.slow
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_thirty_second_traverse_agrees_with_numpy_rover(soil: str) -> None:
    # dt_s = "auto" picks 0.02 s (numpy-rover) and 2 ms Bullet steps here; pinned so as not to pay
    # for the search (tests/terrain_plugins checks the choice).
    scenario = {"soil": soil, "duration_s": 30.0, "dt_s": 0.02}
    # Off-nominal on purpose, so the agreement is not an artefact of the defaults.
    inputs = xr.Dataset(
        {"cohesion": ("sample", [0.9 * BulletRover().parameters(scenario)["cohesion"].nominal])},
        coords={"sample": [7]},
    )
    bullet = BulletRover().simulate(inputs, scenario)
    numpy_rover = NumpyRover().simulate(inputs, scenario)
    assert bullet["status"].values.tolist() == numpy_rover["status"].values.tolist() == ["ok"]

    final = {name: float(bullet[name][0, -1] - numpy_rover[name][0, -1]) for name in ("x", "y", "z")}
    assert np.sqrt(sum(d * d for d in final.values())) < 0.02, final
    travelled = np.hypot(float(numpy_rover["x"][0, -1]), float(numpy_rover["y"][0, -1]))
    assert travelled > 0.1  # the rovers did drive: the agreement is not two rovers standing still

    mean_slip = {b: float(ds["slip_ratio"].mean()) for b, ds in (("bullet", bullet), ("numpy", numpy_rover))}
    assert abs(mean_slip["bullet"] - mean_slip["numpy"]) < 0.03, mean_slip
    # The whole path, not only its end, and the attitude.
    path = np.hypot(bullet["x"] - numpy_rover["x"], bullet["y"] - numpy_rover["y"])
    assert float(path.max()) < 0.02
    for angle in ("roll", "pitch", "yaw"):
        assert float(abs(bullet[angle] - numpy_rover[angle]).max()) < 2.0, angle


@pytest.mark.slow
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_with_short_steps_both_backends_give_the_same_traverse(soil: str) -> None:
    """At numpy-rover's 5 ms step its step error is gone: the two dynamics agree to hundredths of a mm.

    Different integrators (Bullet's semi-implicit Euler on a 10-DOF multibody at 2 ms against a
    linearly implicit Euler on a 6-DOF rigid body at 5 ms) and different wheel-speed control (a
    motor constraint against an ideal one) converge to one solution: what remains is far below any
    physical tolerance, for every output.
    """
    scenario = {"soil": soil, "duration_s": 6.0, "dt_s": 0.005}
    inputs = xr.Dataset({"friction_angle": ("sample", [36.0])})
    bullet = BulletRover().simulate(inputs, scenario)
    numpy_rover = NumpyRover().simulate(inputs, scenario)
    tolerances = {
        "x": 5e-4, "y": 5e-4, "z": 5e-4,  # m
        "roll": 0.01, "pitch": 0.01, "yaw": 0.01,  # deg
        "slip_ratio": 1e-3, "slip_angle": 0.05, "sinkage": 1e-6,
        "fx": 0.05, "fy": 0.05, "fz": 0.05, "torque": 0.005,  # N, N m
    }  # fmt: skip
    for name, tolerance in tolerances.items():
        worst = float(abs(bullet[name] - numpy_rover[name]).max())
        assert worst < tolerance, (name, worst)
