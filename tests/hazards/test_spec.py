"""The study file's [[hazards]]: every problem at once, one clear line each, naming file, key and value."""

# ruff: noqa: E501 -- the expected messages and hazard tables read best one per line

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.errors import StudyError
from uqmob.hazards import Corridor, Goal, Limit, Obstacle, parse_hazards
from uqmob.hazards.geometry import Circle, Polygon, polygon_problem, segments_intersect
from uqmob.registry import register_backend, unregister_backend
from uqmob.study import parse_study

from .test_analytic import TIMES, GaussianLine


class MappedLine(GaussianLine):
    """The straight drive, declaring its outputs and a 20 m x 20 m terrain like a map backend would."""

    name = "test-mapped-line"

    def output_template(self, scenario):
        return xr.Dataset(
            {
                "x": ("time", np.zeros(TIMES.size), {"units": "m"}),
                "y": ("time", np.zeros(TIMES.size), {"units": "m"}),
            },
            coords={"time": TIMES},
        )

    def terrain_extent(self, scenario):
        return (-10.0, 10.0, -10.0, 10.0)


@pytest.fixture
def mapped():
    register_backend(MappedLine)
    yield
    unregister_backend("test-mapped-line")


HEADER = """
[study]
name = "h"
backend = "test-mapped-line"
seed = 1
[parameters.xi]
distribution = "normal"
mean = 0.0
std = 1.0
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 10
"""


def problems_of(text: str) -> list[str]:
    with pytest.raises(StudyError) as info:
        parse_study(HEADER + text, "h.toml")
    return info.value.problems


def test_every_bad_hazard_is_reported_at_once_naming_file_key_and_value(mapped):
    problems = problems_of(
        """
[[hazards]]
name = "bowtie"
kind = "obstacle"
vertices = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]
[[hazards]]
name = "tip"
kind = "limit"
output = "rolll"
above = 30.0
[[hazards]]
name = "far_goal"
kind = "goal"
center = [50.0, 0.0]
radius = 1.0
deadline_s = 30.0
[[hazards]]
name = "rock"
kind = "obstacel"
[[hazards]]
name = "lane"
kind = "corridor"
path = [[0.0, 0.0]]
max_distance = -1.0
"""
    )
    assert problems == [
        "h.toml: hazards[0] (name 'bowtie').vertices = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]: "
        "edges 1 ((0, 0)-(1, 1)) and 3 ((1, 0)-(0, 1)) cross: the polygon intersects itself",
        "h.toml: hazards[1] (name 'tip').output = 'rolll': the backend has no such output; outputs: x, y",
        "h.toml: hazards[2] (name 'far_goal'): the goal region (x 49 to 51, y -1 to 1 m) is not inside the "
        "terrain (x -10 to 10, y -10 to 10 m)",
        "h.toml: hazards[3] (name 'rock').kind = 'obstacel': not allowed (did you mean 'obstacle'?); allowed: "
        "obstacle, goal, corridor, limit, failed",
        "h.toml: hazards[4] (name 'lane').path = [[0.0, 0.0]]: must be an array of at least 2 points [x, y] (metres)",
        "h.toml: hazards[4] (name 'lane').max_distance = -1.0: must be a positive number",
    ]


def test_hazard_problems_come_with_the_other_tables_problems(mapped):
    problems = problems_of(
        """
[[methods]]
name = "mc"
kind = "monte-carlo"
[[hazards]]
kind = "failed"
[[hazards]]
name = "any"
kind = "failed"
"""
    )
    assert any("methods[1]" in p and "duplicate" in p for p in problems)
    assert "h.toml: hazards[0].name: missing; required: a string" in problems
    assert any(
        p.startswith("h.toml: hazards[1] (name 'any').name = 'any': 'any' is reserved") for p in problems
    )


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        ({"kind": "obstacle", "center": [0, 0]}, ".radius: missing; required: a number"),
        (
            {"kind": "obstacle", "center": [0, 0], "radius": 1, "vertices": [[0, 0], [1, 0], [0, 1]]},
            "not both",
        ),
        ({"kind": "obstacle"}, "missing the shape"),
        ({"kind": "obstacle", "vertices": [[0, 0], [1, 0], [2, 0]]}, "no area"),
        ({"kind": "obstacle", "vertices": [[0, 0], [1, 0], [1, 0], [0, 1]]}, "a vertex is repeated"),
        ({"kind": "obstacle", "vertices": [[0, 0], [2, 0], [1, 0], [1, 1]]}, "fold back"),
        (
            {"kind": "obstacle", "center": [0, 0], "radius": 1, "footprint_radius": -0.1},
            "must be a number >= 0",
        ),
        ({"kind": "goal", "center": [0, 0], "radius": 1}, ".deadline_s: missing; required: a number"),
        ({"kind": "limit", "output": "x"}, "give exactly one of 'above' and 'below'"),
        ({"kind": "limit", "output": "x", "above": 1, "below": 0}, "give exactly one of 'above' and 'below'"),
        ({"kind": "limit", "above": 1}, ".output: missing"),
        ({"kind": "limit", "output": "x", "above": True}, ".above = True: must be a finite number"),
        ({"kind": "limit", "output": "x", "above": 1, "sustained_s": -1}, "must be a number >= 0"),
        ({"kind": "failed", "radius": 1}, ".radius = 1: unknown key for a failed hazard"),
        ({"kind": "failed", "rare_event": "subset"}, "did you mean 'subset-simulation'?"),
        ({"kind": "failed", "surrogate_check_runs": -1}, "must be an integer in [0, 10000]"),
    ],
)
def test_each_bad_key_gets_its_own_message(table, expected):
    _, problems = parse_hazards([{"name": "h", **table}], "s.toml")
    assert len(problems) == 1 and expected in problems[0], problems
    assert problems[0].startswith("s.toml: hazards[0] (name 'h')")


def test_good_hazards_parse_into_their_kinds():
    specs, problems = parse_hazards(
        [
            {
                "name": "rock",
                "kind": "obstacle",
                "center": [6.0, -1.5],
                "radius": 0.4,
                "footprint_radius": 0.3,
            },
            {"name": "ridge", "kind": "obstacle", "vertices": [[8, 1], [10, 1], [10, 3]]},
            {"name": "goal", "kind": "goal", "center": [10, 0], "radius": 1, "deadline_s": 60},
            {"name": "lane", "kind": "corridor", "path": [[0, 0], [12, 0]], "max_distance": 1},
            {"name": "tip", "kind": "limit", "output": "roll", "above": 30, "sustained_s": 0.5},
        ],
        "s.toml",
    )
    assert problems == []
    kinds = [type(s.hazard) for s in specs]
    assert kinds == [Obstacle, Obstacle, Goal, Corridor, Limit]
    assert specs[0].hazard.shape == Circle((6.0, -1.5), 0.4) and specs[0].hazard.footprint_radius == 0.3
    assert isinstance(specs[1].hazard.shape, Polygon)


def test_segment_intersection_is_exact_where_floats_round():
    # two segments meeting at a corner exactly; a naive float cross product of nearly collinear
    # points can get the sign wrong, fractions cannot
    assert segments_intersect((0.1, 0.1), (0.3, 0.3), (0.3, 0.3), (0.5, 0.1))
    assert not segments_intersect((0.0, 0.0), (1.0, 1.0), (0.0, 1e-17), (1.0, 1.0 + 1e-15))
    assert polygon_problem([(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (1.0, -1.0)]) != ""


def test_polygon_signed_distance_matches_a_brute_force_reference():
    rng = np.random.default_rng(0)
    star = Polygon(((0, 3), (1, 1), (3, 0), (1, -1), (0, -3), (-1, -1), (-3, 0), (-1, 1)))
    x, y = rng.uniform(-4, 4, 300), rng.uniform(-4, 4, 300)
    sd = star.signed_distance(x, y)
    # reference: distance to densely sampled boundary points; inside by the winding number
    v = np.asarray(star.vertices, dtype=float)
    edges = np.concatenate([np.linspace(a, b, 801) for a, b in zip(v, np.roll(v, -1, axis=0), strict=True)])
    distance = np.min(np.hypot(x[:, None] - edges[None, :, 0], y[:, None] - edges[None, :, 1]), axis=1)
    angles = np.arctan2(edges[None, :, 1] - y[:, None], edges[None, :, 0] - x[:, None])
    winding = np.round(np.sum(np.angle(np.exp(1j * np.diff(angles, axis=1))), axis=1) / (2 * np.pi))
    inside = winding != 0
    assert np.array_equal(sd < 0, inside)
    assert np.allclose(np.abs(sd), distance, atol=3e-3)


def test_a_hazard_on_an_output_the_methods_do_not_fit_is_reported(mapped):
    problems = problems_of(
        """
[analysis]
outputs = ["x"]
[[hazards]]
name = "wall"
kind = "obstacle"
center = [0.0, 0.0]
radius = 1.0
"""
    )
    assert problems == [
        "h.toml: hazards[0] (name 'wall'): reads output 'y', which [analysis].outputs leaves out of the "
        "fitted outputs (x): add it there"
    ]
