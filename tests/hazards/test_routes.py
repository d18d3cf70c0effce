"""Route comparison: [[scenarios]] become studies of their own, and the ranking follows the exact
probabilities of a straight drive whose spread each route sets."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from uqmob.backend import OutputInfo, ParameterInfo, ScenarioKey, function_backend
from uqmob.errors import StudyError
from uqmob.hazards.routes import parse_routes, rank_routes, route_study_texts
from uqmob.registry import register_backend, unregister_backend
from uqmob.runner import run_study
from uqmob.study import parse_study
from uqmob.summary import summarize

TIMES = np.linspace(0.0, 20.0, 41)


@function_backend(
    "test-route-line",
    [ParameterInfo("xi", "1", 0.0, "lateral spread")],
    {"x": OutputInfo("m", ("time",)), "y": OutputInfo("m", ("time",))},
    scenario_keys=[ScenarioKey("spread", "lateral drift per second per unit xi [m/s]", 0.01)],
    coords={"time": TIMES},
)
def RouteLine(params, scenario):
    """A straight drive whose lateral spread is a scenario key."""
    return {"x": 0.1 * TIMES, "y": scenario["spread"] * params["xi"] * TIMES}


STUDY = """
[study]
name = "routes"
backend = "test-route-line"
seed = 2
[scenario]
spread = 0.01
[parameters.xi]
distribution = "normal"
mean = 0.0
std = 1.0
[[methods]]
name = "pce"
kind = "pce"
order = 1
[[hazards]]
name = "wall"
kind = "obstacle"
vertices = [[-99.0, 0.3], [99.0, 0.3], [99.0, 99.0], [-99.0, 99.0]]
[[scenarios]]
name = "spread"
sweep = "spread"
values = [0.03, 0.01, 0.02]
[[scenarios]]
name = "typo"
sprad = 0.02
"""


@pytest.fixture
def backend():
    register_backend(RouteLine)
    yield
    unregister_backend("test-route-line")


@pytest.mark.slow
def test_routes_are_checked_as_studies_and_ranked_as_the_exact_probabilities(backend):
    import tomllib

    routes, problems = parse_routes(tomllib.loads(STUDY)["scenarios"], "routes.toml")
    assert problems == []
    assert [r.name for r in routes] == ["spread-0.03", "spread-0.01", "spread-0.02", "typo"]
    texts = route_study_texts(STUDY, routes)
    # a misspelt key in a route is the loader's usual message for that route's study
    with pytest.raises(StudyError, match=r"\[scenario\]\.sprad = 0\.02: unknown scenario key 'sprad' "):
        parse_study(texts["typo"], "routes.toml [scenarios 'typo']")
    summaries = {}
    for name in ("spread-0.03", "spread-0.01", "spread-0.02"):
        study = parse_study(texts[name], f"routes.toml [scenarios {name!r}]")
        assert study.scenario["spread"] == float(name.split("-")[1]) and len(study.hazards) == 1
        summaries[name] = summarize(run_study(study, None, report=False))
    ranking = rank_routes(summaries)
    assert [row["scenario"] for row in ranking] == ["spread-0.01", "spread-0.02", "spread-0.03"]
    for row in ranking:
        spread = float(row["scenario"].split("-")[1])
        exact = stats.norm.sf(0.3 / (spread * TIMES[-1]))
        low, high = row["interval_95"]
        assert low <= exact <= high and row["method"] == "pce" and row["rank"] >= 1
        assert row["hazards"] == {"wall": row["probability"]}
