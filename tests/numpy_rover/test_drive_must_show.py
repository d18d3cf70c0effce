"""Issue 17's drive-plan checks on numpy-rover: an arc against the kinematic arc corrected for the
run's own slip, waypoint following on a side slope against the open-loop drive, and the ``energy``
output against the integral of the ``torque`` output times the wheel speeds."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import cumulative_trapezoid

from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.drive_plan import kinematic_arc_end
from uqmob_numpy_rover.vehicle import get_vehicle

#: The soils' preset numbers (the paper's nominal cohesion [Pa] and friction angle [deg]).
NOMINAL = {
    "lunar-simulant": xr.Dataset({"cohesion": ("sample", [8000.0]), "friction_angle": ("sample", [37.2])}),
    "toyoura-sand": xr.Dataset({"cohesion": ("sample", [80.0]), "friction_angle": ("sample", [38.0])}),
}


def _run(soil="lunar-simulant", **scenario):
    return NumpyRover().simulate(NOMINAL[soil], {"soil": soil, "dt_s": 0.02, **scenario})


@pytest.mark.parametrize("curvature", [1.0, 2.0])
def test_an_arc_on_flat_ground_ends_where_the_kinematic_arc_corrected_for_the_runs_slip_does(curvature):
    duration, speed = 40.0, 0.3
    out = _run(
        slope_deg=0.0, duration_s=duration, output_interval_s=0.5,
        drive=[{"duration_s": duration, "wheel_speed_rad_s": speed, "curvature_1_m": curvature}],
    ).isel(sample=0)  # fmt: skip
    assert str(out["status"].values) == "ok"
    # the slip over the wheels and the drive: not at t = 0 (the rover at rest, slip 1) nor at the
    # end, where the plan is over and the stopped wheels report -1
    slip = float(out["slip_ratio"].isel(time=slice(1, -1)).mean())
    x, y, _ = kinematic_arc_end(speed, get_vehicle(None).wheel_radius, curvature, duration, slip)
    end = np.array([float(out["x"][-1]), float(out["y"][-1])])
    assert np.hypot(*(end - [x, y])) < 0.005  # 5 mm after about 0.45 m of arc
    # and the slip correction matters: the arc of the rim speed alone misses by decimetres
    x0, y0, _ = kinematic_arc_end(speed, get_vehicle(None).wheel_radius, curvature, duration, 0.0)
    assert np.hypot(*(end - [x0, y0])) > 0.1


@pytest.mark.slow
def test_waypoint_following_on_a_side_slope_bounds_the_cross_track_error_where_the_open_loop_drive_drifts():
    """On 5 deg of Toyoura sand (on the paper's 10 deg the steered rover slides more than it gains:
    docs/rover.md, "Drive plans and waypoints")."""
    common = {"soil": "toyoura-sand", "slope_deg": 5.0, "duration_s": 60.0, "output_interval_s": 0.5}
    sand = NOMINAL["toyoura-sand"]
    followed = NumpyRover().simulate(sand, {**common, "waypoints": [[1.5, 0.0]]}).isel(sample=0)
    open_loop = NumpyRover().simulate(sand, common).isel(sample=0)
    drift = abs(float(open_loop["y"][-1]))
    worst = float(np.abs(followed["cross_track_error"]).max())
    assert drift > 0.1  # the open-loop drive slides a decimetre and more downhill
    assert worst < 0.5 * drift and worst < 0.06, (worst, drift)
    # the cross-track error of a path along +x is the lateral position itself (left positive)
    np.testing.assert_allclose(followed["cross_track_error"], followed["y"], atol=1e-9)


def test_the_energy_output_is_the_integral_of_torque_times_wheel_speed():
    speeds = np.array([0.3, 0.35, 0.25, 0.3])
    out = _run(slope_deg=10.0, duration_s=10.0, output_interval_s=0.02, wheel_speed_rad_s=speeds.tolist())
    out = out.isel(sample=0)
    power = (out["torque"].transpose("time", "wheel").values * speeds).sum(axis=1)
    work = cumulative_trapezoid(power, out["time"].values, initial=0.0)
    np.testing.assert_allclose(out["energy"].values, work, rtol=1e-9, atol=1e-12)
    assert work[-1] > 0.0  # the motors work against the soil
