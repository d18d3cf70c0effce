"""Why a sample is not ``ok``: stuck by its wheels' headway, sliding away, and what a scenario may say."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.errors import ParameterError, ScenarioError
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.scenario import SCENARIO_KEYS, parse_scenario
from uqmob_numpy_rover.simulation import DIVERGED_DETAIL, STUCK_SPEED_FRACTION, Drive, stuck_reasons

NOMINAL = xr.Dataset({"cohesion": ("sample", [8000.0])})
#: A fixed step: a rover sliding back down has no converged step (each halving moves it by half as much).
UPHILL = {"soil": "lunar-simulant", "heading_deg": 90.0, "duration_s": 20.0, "dt_s": 0.02}
STUCK_BACKWARDS = "stuck: no headway over the last quarter of the run (the wheels advanced at -"


def test_a_rover_sliding_back_down_the_fall_line_is_stuck_not_ok(rover: NumpyRover) -> None:
    """Uphill on the lunar simulant the wheels cannot hold 3 deg or more: the rover slides back.

    Before, "stuck" asked how far the body moved in any direction, so sliding backwards counted as
    progress and the run read ``ok``; judged by slip ratio, a slide faster than the rim (slip -1
    after the mirror) still read ``ok``. Headway along the driven direction catches every case.
    """
    for slope, wheel_speed in ((3.0, 0.3), (5.0, 0.3), (6.0, 0.3), (5.0, 0.05)):
        out = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": slope, "wheel_speed_rad_s": wheel_speed})
        assert out["x"].values[0, -1] < -0.1  # slid back down
        (status,) = out["status"].values
        assert status.startswith(STUCK_BACKWARDS), (slope, wheel_speed, status)
    # Reversing down the other way round is the mirror image: it slides forward, against its drive.
    out = rover.simulate(
        NOMINAL, {**UPHILL, "slope_deg": 5.0, "heading_deg": -90.0, "wheel_speed_rad_s": -0.3}
    )
    assert out["x"].values[0, -1] > 0.1 and out["status"].values[0].startswith(STUCK_BACKWARDS)
    # Across the slope at the same angle it drives on (the paper's case), and so does a gentler climb.
    across = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 3.0, "heading_deg": 0.0})
    assert across["status"].values.tolist() == ["ok"] and across["x"].values[0, -1] > 0.1
    gentle = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 2.0})
    assert gentle["status"].values.tolist() == ["ok"] and gentle["x"].values[0, -1] > 0.03


def test_sliding_away_down_a_steep_fall_line_reads_as_such(rover: NumpyRover) -> None:
    out = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 10.0})
    (status,) = out["status"].values
    assert status.startswith("diverged at t = ") and status.endswith(DIVERGED_DETAIL), status
    recorded = out["x"].values[0]
    assert recorded[np.isfinite(recorded)][-1] < -1.0  # it was sliding back, not blowing up in place


def test_a_turning_crabbing_reversing_or_skid_steering_rover_is_not_stuck(rover: NumpyRover) -> None:
    """Headway is judged per wheel, along its rolling direction, from the path and the yaw rate."""
    for steering, speed in (
        ([20.0, 20.0, -20.0, -20.0], 0.3),  # a turn
        (25.0, 0.3),  # crabbing
        (0.0, -0.3),  # reversing
        (0.0, [-0.3, 0.3, -0.3, 0.3]),  # turning on the spot by wheel speeds
    ):
        scenario = {
            "slope_deg": 0.0,
            "duration_s": 20.0,
            "steering_deg": steering,
            "wheel_speed_rad_s": speed,
        }
        out = rover.simulate(NOMINAL, scenario)
        assert out["status"].values.tolist() == ["ok"], (steering, speed, out["status"].values)


OFFSETS = np.array([[0.165, 0.12, 0.0], [0.165, -0.12, 0.0], [-0.165, 0.12, 0.0], [-0.165, -0.12, 0.0]])


def test_stuck_reasons_reads_each_wheels_headway_over_the_last_quarter() -> None:
    t = np.arange(9) * 0.5
    rim = 0.055 * 0.3
    drive = Drive(np.full(4, 0.3), np.zeros(4))

    def path(vx: float, vy: float = 0.0) -> np.ndarray:
        return np.stack([vx * t, vy * t, 0.0 * t], -1)

    def reasons(positions, yaw=None, drive=drive):
        yaw = np.zeros(positions.shape[:2]) if yaw is None else yaw
        return stuck_reasons(positions, yaw, drive, 0.055, 0.5, OFFSETS)

    slow = path(0.5 * STUCK_SPEED_FRACTION * rim)
    fine = path(2.0 * STUCK_SPEED_FRACTION * rim)
    sideways = path(0.0, 0.01)  # drifting downhill only
    back_fast = path(-3.0 * rim)
    found = reasons(np.stack([slow, fine, sideways, back_fast]))
    assert [bool(r) for r in found] == [True, False, True, True]
    assert found[3] == STUCK_BACKWARDS + "300 % of their rim speed)"
    # The heading counts: the same path is good headway for a rover facing along it (yaw 90 deg).
    assert reasons(sideways[None], np.full((1, 9), np.pi / 2)) == [""]
    # Turning on the spot (left wheels back, right wheels forward at the rim speed): no body motion,
    # but every wheel rolls where it is driven; yaw rate = rim / half track.
    spin = Drive(np.array([-0.3, 0.3, -0.3, 0.3]), np.zeros(4))
    yaw = (rim / 0.12) * t
    assert reasons(path(0.0)[None], yaw[None], spin) == [""]
    assert reasons(path(0.0)[None], None, spin) != [""]  # the same command with no yaw: stuck
    # Only the last quarter counts: a rover that spun at first and then drove off is not stuck.
    recovered = fine.copy()
    recovered[:6] = 0.0
    recovered[6:] -= recovered[6]
    assert reasons(recovered[None]) == [""]
    # Wheels that stand still are not judged, nor is a run too short to have a last quarter,
    # nor a failed sample (NaN record), and no samples give no verdicts.
    still = Drive(np.zeros(4), np.zeros(4))
    assert reasons(np.stack([slow, back_fast]), drive=still) == ["", ""]
    assert reasons(np.stack([slow, back_fast])[:, :1]) == ["", ""]
    assert reasons(np.full((1, 9, 3), np.nan)) == [""]
    assert reasons(np.empty((0, 9, 3))) == []


DEFAULTS = {k.name: k.default for k in SCENARIO_KEYS}


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"duration_s": 1.3}, "duration_s = 1.3: must be a whole multiple of output_interval_s = 0.5"),
        ({"duration_s": 0.05, "output_interval_s": 0.02}, "duration_s = 0.05: must be a whole multiple"),
        ({"duration_s": 0.3}, "duration_s = 0.3: must be a whole multiple"),
    ],
)
def test_a_duration_that_would_end_between_outputs_is_rejected(changes, fragment) -> None:
    """Before, the run's last stretch was simulated and silently dropped from the outputs."""
    with pytest.raises(ScenarioError, match=fragment):
        parse_scenario({**DEFAULTS, **changes})


def test_numpy_numbers_are_numbers() -> None:
    sc = parse_scenario(
        {
            **DEFAULTS,
            "slope_deg": np.int64(10),
            "dt_s": np.float64(0.02),
            "wheel_speed_rad_s": np.full(4, 0.3),
        }
    )
    assert sc.slope_deg == 10.0 and sc.dt_s == 0.02 and sc.wheel_speed_rad_s.tolist() == [0.3] * 4
    with pytest.raises(ScenarioError, match=r"slope_deg = np\.True_"):
        parse_scenario({**DEFAULTS, "slope_deg": np.True_})


def test_output_times_are_the_times_a_user_types(rover: NumpyRover) -> None:
    out = rover.simulate(NOMINAL, {"duration_s": 0.45, "dt_s": 0.03, "output_interval_s": 0.09})
    assert out["time"].values.tolist() == [0.0, 0.09, 0.18, 0.27, 0.36, 0.45]
    assert out["x"].sel(time=0.45).values[0] == out["x"].values[0, -1]


def test_non_numeric_inputs_name_the_parameter(rover: NumpyRover) -> None:
    for values, dtype in ((["8000"], "<U4"), ([True], "bool")):
        with pytest.raises(
            ParameterError, match=f"parameter 'cohesion' must hold numbers, got dtype {dtype}"
        ):
            rover.simulate(xr.Dataset({"cohesion": ("sample", values)}), {"duration_s": 1.0})


def test_numbers_held_as_objects_are_numbers_and_other_objects_are_named(rover: NumpyRover) -> None:
    as_objects = xr.Dataset({"cohesion": ("sample", np.array([8000.0], dtype=object))})
    assert rover.simulate(as_objects, {"duration_s": 0.5})["status"].values.tolist() == ["ok"]
    for value in ("a", None):
        inputs = xr.Dataset({"cohesion": ("sample", np.array([value], dtype=object))})
        with pytest.raises(ParameterError, match=rf"got dtype object \(first value {value!r}\)"):
            rover.simulate(inputs, {"duration_s": 0.5})
