"""Each hazard kind against a hand-computed verdict, and failed runs counted by every method."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from uqmob.backend import OutputInfo, ParameterInfo, function_backend
from uqmob.hazards import estimate_hazards, parse_hazards
from uqmob.hazards.evaluate import judge
from uqmob.hazards.geometry import Circle, Polygon, Polyline
from uqmob.hazards.kinds import Corridor, Goal, Limit, Obstacle
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace

TIME = np.linspace(0.0, 10.0, 21)


def test_goal_is_judged_at_the_deadline_from_the_first_entry():
    # x = v t reaches the disc around x = 3 (radius 0.5) at t = 2.5 / v
    speeds = np.array([[0.2], [0.5], [1.0]])
    x, y = speeds * TIME, np.zeros((3, TIME.size))
    goal = Goal("goal", region=Circle((3.0, 0.0), 0.5), deadline_s=6.0)
    verdicts = judge([goal], {"x": x, "y": y}, TIME)
    # 0.2 m/s reaches it at 12.5 s (too late); 0.5 m/s at 5 s; 1 m/s at 2.5 s and leaves it: still reached
    assert verdicts.passage["goal"][:, -1].tolist() == [True, False, False]
    # nothing is judged before the deadline
    assert not verdicts.passage["goal"][:, TIME < 6.0].any()
    assert verdicts.passage["goal"][0, TIME >= 6.0].all()
    # the margin of the slow run: nearest approach by 6 s is x = 1.2, 1.3 m from the disc
    assert verdicts.margin["goal"][0] == pytest.approx(1.3)


def test_deadline_after_the_runs_is_a_clear_error():
    goal = Goal("goal", region=Circle((3.0, 0.0), 0.5), deadline_s=60.0)
    with pytest.raises(ValueError, match=r"deadline_s = 60 is after the end of the runs \(10 s\)"):
        judge([goal], {"x": np.zeros((1, TIME.size)), "y": np.zeros((1, TIME.size))}, TIME)


def test_corridor_and_footprint():
    x = np.array([[0.0, 5.0, 10.0]])
    y = np.array([[0.0, 0.9, 1.2]])
    corridor = Corridor("lane", path=Polyline(((0.0, 0.0), (20.0, 0.0))), max_distance=1.0)
    rock = Obstacle("rock", shape=Circle((10.0, 2.0), 0.5), footprint_radius=0.35)
    v = judge([corridor, rock], {"x": x, "y": y}, np.arange(3.0))
    assert v.passage["lane"].tolist() == [[False, False, True]]
    # at (10, 1.2) the rover's edge is 0.8 - 0.5 - 0.35 = -0.05 m from the rock: touching
    assert v.passage["rock"].tolist() == [[False, False, True]]
    assert v.margin["rock"][0] == pytest.approx(0.05)
    assert v.any_passage().tolist() == [[False, False, True]]


def test_sustained_limit_needs_the_whole_duration_and_any_wheel():
    # slip per (sample, time, wheel): wheel 1 of sample 0 stays above 0.9 from t = 2 to t = 5
    slip = np.zeros((2, 8, 2))
    slip[0, 2:6, 1] = 0.95
    slip[1, 2:4, 0] = 0.95  # only 1 s above
    time = np.arange(8.0)
    limit = Limit("slipping", output="slip", above=0.9, sustained_s=3.0)
    v = judge([limit], {"slip": slip}, time)
    assert v.passage["slipping"][0].tolist() == [False] * 5 + [True] * 3
    assert not v.passage["slipping"][1].any()
    below = Limit("low", output="slip", below=-0.5)
    assert not judge([below], {"slip": slip}, time).passage["low"].any()


SPACE = ParameterSpace.from_mapping({"xi": {"distribution": "normal", "mean": 0.0, "std": 1.0}})


@function_backend(
    "test-stalling-line",
    [ParameterInfo("xi", "1", 0.0, "spread")],
    {"x": OutputInfo("m", ("time",)), "y": OutputInfo("m", ("time",))},
    coords={"time": TIME},
)
def StallingLine(params, scenario):
    """Fails (the rover 'stalls') when xi > 1; otherwise drifts by 0.1 xi m/s."""
    if params["xi"] > 1.0:
        raise RuntimeError("stalled")
    return {"x": 0.1 * TIME, "y": 0.1 * params["xi"] * TIME}


def test_failed_runs_count_as_their_own_hazard_and_in_any():
    specs, problems = parse_hazards(
        [
            {"name": "stalled", "kind": "failed"},
            {
                "name": "left",
                "kind": "obstacle",
                "vertices": [[-99, -0.5], [99, -0.5], [99, -99], [-99, -99]],
            },
        ],
        "t.toml",
    )
    assert problems == []
    method = make_method("monte-carlo", SPACE, samples=2000)
    design = method.design(seed=2)
    runs = StallingLine().simulate(design, {})
    report = estimate_hazards(specs, method.analyze(design, runs), runs)
    xi = design["xi"].values
    n_failed = int(np.count_nonzero(xi > 1.0))
    assert report.best("stalled").details["events"] == n_failed
    # "left" is judged on the runs that have a path: y(10) = xi < -0.5
    left = report.best("left")
    assert left.details == {"events": int(np.count_nonzero(xi < -0.5)), "samples": 2000 - n_failed}
    # "any": every failed run, and every ok run that went left
    assert report.best("any").details["events"] == n_failed + int(np.count_nonzero(xi < -0.5))
    lo, hi = report.best("any").interval_95
    assert lo < stats.norm.sf(1.0) + stats.norm.cdf(-0.5) < hi


def test_pce_reports_the_failed_fraction_of_its_design_runs():
    specs, _ = parse_hazards(
        [
            {"name": "stalled", "kind": "failed"},
            {
                "name": "left",
                "kind": "obstacle",
                "center": [1.0, -1.0],
                "radius": 0.5,
                "surrogate_check_runs": 0,
            },
        ],
        "t.toml",
    )
    method = make_method("pce", SPACE, order=1, design="latin-hypercube", samples=40, allow_failed_runs=True)
    design = method.design(seed=1)
    runs = StallingLine().simulate(design, {})
    result = method.analyze(design, runs)
    report = estimate_hazards(specs, result, runs, surrogate_samples=2**12)
    n_failed = int(np.count_nonzero(design["xi"].values > 1.0))
    assert report.best("stalled").estimator == "design runs"
    assert report.best("stalled").probability == pytest.approx(n_failed / 40)
    p_fail, p_left = n_failed / 40, report.best("left").probability
    assert report.best("any").probability == pytest.approx(p_fail + (1 - p_fail) * p_left)
    assert isinstance(runs, xr.Dataset)


@pytest.mark.parametrize(
    "hazard",
    [
        Obstacle("disc", shape=Circle((1.0, 0.5), 0.7), footprint_radius=0.2),
        Obstacle(
            "star",
            shape=Polygon(((0, 3), (1, 1), (3, 0), (1, -1), (0, -3), (-1, -1), (-3, 0), (-1, 1))),
            footprint_radius=0.1,
        ),
        Corridor("lane", path=Polyline(((-2.0, 0.0), (1.0, 1.0), (3.0, -1.0))), max_distance=0.8),
        Goal("goal", region=Polygon(((1, 1), (2, 1), (2, 2), (1, 2))), deadline_s=7.0),
        Limit("far", output="x", above=1.5, sustained_s=1.5),
        Limit("low", output="y", below=-1.0),
    ],
    ids=lambda h: h.name,
)
def test_compiled_verdict_equals_the_reduced_limit_state(hazard):
    """The kernels (first passage and margin in one pass, pruned by a bounding box) against the
    plain reduction of the limit state over time, on random walks crossing every shape."""
    rng = np.random.default_rng(4)
    time = np.linspace(0.0, 10.0, 41)
    x = np.cumsum(rng.normal(0, 0.3, (500, time.size)), axis=1) + rng.uniform(-2, 2, (500, 1))
    y = np.cumsum(rng.normal(0, 0.3, (500, time.size)), axis=1) + rng.uniform(-2, 2, (500, 1))
    values = {"x": x, "y": y}
    g = hazard.limit_state(values, time)
    above = g > 0
    expected_first = np.where(above.any(axis=1), above.argmax(axis=1), time.size)
    first, margin = hazard.verdict(values, time)
    assert 20 < np.count_nonzero(first < time.size) < 500  # the walks meet the hazard, not all of them
    assert np.array_equal(first, expected_first)
    assert np.allclose(margin, g.max(axis=1), rtol=0, atol=1e-12)
