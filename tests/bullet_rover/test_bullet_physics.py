"""Physics of the Bullet rover: rest, symmetry, steering, and the wheel-speed control it stands on."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.frames import Slope
from uqmob_numpy_rover.simulation import Drive, RoverSystem
from uqmob_numpy_rover.vehicle import Vehicle
from uqmob_terramechanics.soil import get_soil

ONE = xr.Dataset({"cohesion": ("sample", [8000.0])})
G = 9.81


@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_a_parked_rover_rests_at_the_static_sinkage_carrying_its_weight(soil: str) -> None:
    scenario = {"soil": soil, "slope_deg": 0.0, "wheel_speed_rad_s": 0.0, "duration_s": 2.0, "dt_s": 0.01}
    out = BulletRover().simulate(ONE, scenario)
    assert out["status"].values[0] == "ok"  # not "stuck": its wheels are told to stand still
    drift = np.hypot(out["x"] - out["x"][:, 0], out["y"] - out["y"][:, 0])
    assert float(drift.max()) < 1e-9
    assert float(abs(out["z"] - out["z"][:, 0]).max()) < 1e-6
    weight = float(Vehicle().total_mass) * G
    np.testing.assert_allclose(out["fz"].isel(time=-1).sum("wheel"), weight, rtol=1e-4)
    system = RoverSystem(
        Vehicle(), get_soil(soil), BulletRover().model, Slope(0.0), Drive(np.zeros(4), np.zeros(4)), 1
    )
    np.testing.assert_allclose(out["sinkage"].isel(time=-1), system.static_sinkage[0, 0], rtol=1e-3)


def test_driving_straight_on_flat_ground_stays_left_right_symmetric() -> None:
    scenario = {"slope_deg": 0.0, "duration_s": 3.0, "dt_s": 0.01}
    out = BulletRover().simulate(ONE, scenario)
    assert out["status"].values[0] == "ok"
    assert float(out["x"][0, -1]) > 0.02  # it drives forward
    # Bullet solves the four motor constraints one after another (Gauss-Seidel): that order leaves a
    # round-off-sized asymmetry (about 1e-9 deg of yaw per second), nothing physical.
    assert float(abs(out["y"]).max()) < 1e-9
    for name in ("roll", "yaw"):
        assert float(abs(out[name]).max()) < 1e-6, name
    left, right = out.sel(wheel=["front_left", "rear_left"]), out.sel(wheel=["front_right", "rear_right"])
    np.testing.assert_allclose(left["slip_ratio"].values, right["slip_ratio"].values, atol=1e-9)
    np.testing.assert_allclose(left["fy"].values, -right["fy"].values, atol=1e-7)


def test_steering_left_turns_left_like_numpy_rover() -> None:
    scenario = {
        "slope_deg": 0.0,
        "steering_deg": [10.0, 10.0, -10.0, -10.0],
        "duration_s": 3.0,
        "dt_s": 0.005,
    }
    bullet = BulletRover().simulate(ONE, scenario)
    numpy_rover = NumpyRover().simulate(ONE, scenario)
    assert float(bullet["yaw"][0, -1]) > 0.5  # deg: a visible left turn
    np.testing.assert_allclose(bullet["yaw"].values, numpy_rover["yaw"].values, atol=0.01)
    np.testing.assert_allclose(bullet["y"].values, numpy_rover["y"].values, atol=1e-4)
