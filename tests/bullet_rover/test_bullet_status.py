"""bullet-rover judges a failed or stuck run by numpy-rover's rules, in its words."""

from __future__ import annotations

import xarray as xr

from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.simulation import DIVERGED_DETAIL

NOMINAL = xr.Dataset({"cohesion": ("sample", [8000.0])})
#: A fixed step: a rover sliding back down has no converged step (each halving moves it by half as much).
UPHILL = {"soil": "lunar-simulant", "heading_deg": 90.0, "duration_s": 20.0, "dt_s": 0.02}


def test_sliding_back_down_the_fall_line_is_stuck_and_a_steep_one_slides_away() -> None:
    """As in numpy-rover (tests/numpy_rover/test_rover_status.py): 3 deg stuck, 10 deg away.

    Headway is read from the recorded path, so the jolts of Bullet's wheel joints at full slip
    (one output can read a full skid) do not matter.
    """
    rover = BulletRover()
    (status,) = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 3.0})["status"].values
    assert status.startswith(
        "stuck: no headway over the last quarter of the run (the wheels advanced at -"
    ), status
    out = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 10.0, "duration_s": 10.0})
    (status,) = out["status"].values
    assert status.startswith("diverged at t = ") and status.endswith(DIVERGED_DETAIL), status
