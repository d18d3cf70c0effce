"""numpy-rover driven by a drive plan or a waypoint follower (commands that change over the run)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob_numpy_rover.backend import NumpyRover

INPUTS = xr.Dataset({"cohesion": ("sample", [7000.0, 9000.0])})


def test_a_plan_drives_then_stops_and_its_first_leg_is_the_constant_command() -> None:
    rover = NumpyRover()
    base = {"slope_deg": 0.0, "dt_s": 0.02, "output_interval_s": 1.0}
    plan = rover.simulate(
        INPUTS,
        {**base, "duration_s": 10.0, "drive": [
            {"duration_s": 5.0, "wheel_speed_rad_s": 0.6},
            {"duration_s": 5.0, "wheel_speed_rad_s": 0.0},
        ]},
    )  # fmt: skip
    constant = rover.simulate(INPUTS, {**base, "duration_s": 4.0, "wheel_speed_rad_s": 0.6})
    assert plan["status"].values.tolist() == ["ok", "ok"]  # stopped wheels: not judged stuck; audit silent
    first = plan.sel(time=slice(0.0, 4.0))  # at t = 5 s the stop applies (commands from t on)
    for name in ("x", "y", "slip_ratio", "energy"):
        np.testing.assert_allclose(first[name].values, constant[name].values, rtol=1e-12, atol=1e-15)
    x = plan["x"].values
    assert (np.abs(x[:, -1] - x[:, -3]) < 1e-4).all()  # parked: the last two seconds stand still
    assert (plan["energy"].values[:, -1] - plan["energy"].values[:, 5] < 1e-3).all()  # no motor work


@pytest.mark.slow  # the numpy reference engine over 30 s
def test_waypoints_are_reached_with_their_outputs_and_both_engines_agree() -> None:
    scenario = {
        "slope_deg": 0.0, "duration_s": 30.0, "dt_s": 0.02, "output_interval_s": 1.0,
        "waypoints": [[0.3, 0.0], [0.5, 0.2]], "controller": {"speed_rad_s": 0.6},
    }  # fmt: skip
    fast = NumpyRover().simulate(INPUTS, scenario)
    reference = NumpyRover(engine="numpy").simulate(INPUTS, scenario)
    assert fast["status"].values.tolist() == ["ok", "ok"]
    assert {"cross_track_error", "time_to_goal"} <= set(NumpyRover().output_template(scenario).data_vars)
    goal = fast["time_to_goal"].values
    assert np.isfinite(goal).all() and (goal < 28.0).all() and fast["time_to_goal"].attrs["units"] == "s"
    end = np.hypot(fast["x"].values[:, -1] - 0.5, fast["y"].values[:, -1] - 0.2)
    assert (end <= 0.05 + 1e-3).all()
    assert np.nanmax(np.abs(fast["cross_track_error"].values)) < 0.05
    # The engines agree at round-off until the goal; the stop is a yes/no decision at a control
    # update, which round-off may move by one update (at most one interval of travel, 1.1 cm).
    before = fast["time"].values < goal.min() - 1.0
    for name in ("x", "y", "yaw", "cross_track_error"):
        np.testing.assert_allclose(
            fast[name].values[:, before], reference[name].values[:, before], rtol=1e-8, atol=1e-10
        )
    for name in ("x", "y"):
        np.testing.assert_allclose(fast[name].values, reference[name].values, atol=0.011)
