"""Why a sample is not ``ok``: stuck by its wheels' headway, sliding away, and what a scenario may say."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.errors import ParameterError, ScenarioError
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.scenario import SCENARIO_KEYS, parse_scenario
from uqmob_numpy_rover.simulation import DIVERGED_DETAIL, STUCK_SPEED_FRACTION, stuck_reasons

NOMINAL = xr.Dataset({"cohesion": ("sample", [8000.0])})
UPHILL = {"soil": "lunar-simulant", "heading_deg": 90.0, "duration_s": 20.0}


def test_a_rover_sliding_back_down_the_fall_line_is_stuck_not_ok(rover: NumpyRover) -> None:
    """At 3 deg uphill on the lunar simulant the wheels spin (slip 1) and the rover slides back.

    Before, "stuck" asked how far the body moved in any direction, so sliding backwards counted as
    progress and the run read ``ok``.
    """
    out = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 3.0})
    assert out["x"].values[0, -1] < -0.1  # slid back down
    (status,) = out["status"].values
    assert status.startswith("stuck: the wheels advanced at 0 % of their rim speed"), status
    # Across the slope at the same angle it drives on (the paper's case), and so does a gentler climb.
    across = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 3.0, "heading_deg": 0.0})
    assert across["status"].values.tolist() == ["ok"] and across["x"].values[0, -1] > 0.1


def test_sliding_away_down_a_steep_fall_line_reads_as_such(rover: NumpyRover) -> None:
    out = rover.simulate(NOMINAL, {**UPHILL, "slope_deg": 10.0})
    (status,) = out["status"].values
    assert status.startswith("diverged at t = ") and status.endswith(DIVERGED_DETAIL), status
    recorded = out["x"].values[0]
    assert recorded[np.isfinite(recorded)][-1] < -1.0  # it was sliding back, not blowing up in place


def test_a_turning_or_crabbing_rover_is_not_stuck(rover: NumpyRover) -> None:
    """Headway is judged along each wheel's rolling direction, not along the initial heading."""
    for steering in ([20.0, 20.0, -20.0, -20.0], 25.0):  # a turn; all four wheels steered alike (crab)
        out = rover.simulate(NOMINAL, {"slope_deg": 0.0, "duration_s": 20.0, "steering_deg": steering})
        assert out["status"].values.tolist() == ["ok"], (steering, out["status"].values)


def test_stuck_reasons_reads_the_median_headway_of_the_turning_wheels() -> None:
    speed = np.array([0.3, 0.3, 0.3, 0.3])
    spinning = np.full((1, 9, 4), 1.0)
    glitch = spinning.copy()
    glitch[0, 7] = -1.0  # one output where all four read full skid (a jolt), in the last quarter
    rolling = np.full((1, 9, 4), 1.0 - 2 * STUCK_SPEED_FRACTION)
    reasons = stuck_reasons(np.concatenate([spinning, glitch, rolling]), speed)
    assert [bool(r) for r in reasons] == [True, True, False]
    # Only the last quarter counts: a rover that spun at first and then drove off is not stuck.
    recovered = spinning.copy()
    recovered[0, 6:] = 0.3
    assert stuck_reasons(recovered, speed) == [""]
    # Wheels that do not turn are not judged, nor is a run too short to have a last quarter.
    assert stuck_reasons(spinning, np.zeros(4)) == [""]
    assert stuck_reasons(spinning[:, :1], speed) == [""]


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
