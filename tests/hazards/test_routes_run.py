"""[[scenarios]] wired end to end: the loader checks every route, the runner runs each into
OUT/scenarios/NAME, summary.json ranks them and report.md maps them.

The backend is third-party style (uqmob.backend.function_backend, given to the API as a class):
a straight drive whose lateral position is ``spread * xi * t`` with ``xi ~ N(0, 1)``, so the
probability of crossing the wall ``y > 0.3`` by ``t = T`` is exactly ``Phi(-0.3 / (spread T))``
(the path is monotone in time, so first passage is the end). The spreads are swept in an order
that is not the safe order, so the ranking must come from the numbers.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

import uqmob
from uqmob.api import study_toml
from uqmob.backend import OutputInfo, ParameterInfo, ScenarioKey, function_backend
from uqmob.cli import main
from uqmob.errors import StudyError
from uqmob.registry import unregister_backend
from uqmob.routes_run import RoutesRun

TIMES = np.linspace(0.0, 20.0, 21)
WALL = 0.3


@function_backend(
    "test-routes-run-line",
    [ParameterInfo("xi", "1", 0.0, "lateral spread")],
    {"x": OutputInfo("m", ("time",)), "y": OutputInfo("m", ("time",)), "energy": OutputInfo("J", ("time",))},
    scenario_keys=[ScenarioKey("spread", "lateral drift per second per unit xi [m/s]", 0.01)],
    coords={"time": TIMES},
)
def Line(params, scenario):
    """A straight drive whose lateral spread is a scenario key; energy grows with it."""
    y = scenario["spread"] * params["xi"] * TIMES
    return {"x": 0.1 * TIMES, "y": y, "energy": 5.0 * TIMES * (1.0 + 100.0 * scenario["spread"])}


@pytest.fixture(autouse=True)
def _registered_only_here():
    yield
    unregister_backend("test-routes-run-line")  # the API registers a backend class given in a study


def study(scenarios=None, **method):
    data = {
        "study": {"name": "lines", "backend": Line, "seed": 3},
        "scenario": {"spread": 0.01},
        "parameters": {"xi": {"distribution": "normal", "mean": 0.0, "std": 1.0}},
        "methods": [{"name": "pce", "kind": "pce", "order": 1, **method}],
        "hazards": [
            {"name": "wall", "kind": "obstacle", "vertices": [[-99, WALL], [99, WALL], [99, 99], [-99, 99]]},
            # every run reaches it (|y| < 5 m needs |xi| < 8): "any" is the wall alone
            {"name": "arrive", "kind": "goal", "center": [2.0, 0.0], "radius": 5.0, "deadline_s": 20.0},
        ],
    }
    if scenarios is not None:
        data["scenarios"] = scenarios
    return data


SWEEP = [{"name": "spread", "sweep": "spread", "values": [0.03, 0.01, 0.02]}]


def exact(spread: float) -> float:
    return float(stats.norm.sf(WALL / (spread * TIMES[-1])))


@pytest.mark.slow
def test_uqmob_run_runs_each_route_and_ranks_them_as_the_exact_probabilities(tmp_path, capsys):
    uqmob.register_backend(Line)
    text = study_toml({**study(SWEEP), "study": {"name": "lines", "backend": Line.name, "seed": 3}})
    (tmp_path / "lines.toml").write_text(text)
    out = tmp_path / "out"
    # without the routes' own reports (the runner's usual report, tested elsewhere; they cost most)
    assert main(["run", str(tmp_path / "lines.toml"), "--out", str(out), "--quiet", "--no-report"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in printed[:3]] == [
        "1. spread-0.01",
        "2. spread-0.02",
        "3. spread-0.03",
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"study", "backend", "seed", "study_sha256", "warnings", "scenarios", "ranking"}
    assert list(summary["scenarios"]) == ["spread-0.03", "spread-0.01", "spread-0.02"]
    for name, entry in summary["scenarios"].items():
        assert entry["overrides"] == {"spread": float(name.split("-")[1])}
        assert set(entry["methods"]["pce"]["hazards"]) == {"wall", "arrive", "any"}
        # each route is a complete study folder of its own
        assert json.loads((out / "scenarios" / name / "summary.json").read_text())["methods"]
        assert (out / "scenarios" / name / "pce.nc").is_file()
    ranking = summary["ranking"]
    # exact: 0.0668 (0.01) < 0.2266 (0.02) < 0.3085 (0.03)
    assert [row["scenario"] for row in ranking] == ["spread-0.01", "spread-0.02", "spread-0.03"]
    assert [row["rank"] for row in ranking] == [1, 2, 3]
    for row in ranking:
        spread = float(row["scenario"].split("-")[1])
        low, high = row["interval_95"]
        assert low <= exact(spread) <= high
        assert row["probability"] == pytest.approx(exact(spread), rel=0.02)
        assert row["hazards"]["arrive"] == 0.0 and row["hazards"]["wall"] == pytest.approx(row["probability"])
        # energy is deterministic per route: 5 T (1 + 100 spread), mean and range alike
        energy = 5.0 * TIMES[-1] * (1.0 + 100.0 * spread)
        assert row["energy"]["mean"] == pytest.approx(energy)
        assert row["energy"]["range_95"] == pytest.approx([energy, energy])
    # the same through the Python API: every run comes from the routes' caches; then the top report
    from uqmob.report.hazards_section import write_routes_report

    again = uqmob.run(study(SWEEP), out, report=False)
    assert isinstance(again, RoutesRun) and again.ranking == ranking
    report = write_routes_report(again).read_text()
    table = [line for line in report.splitlines() if line.startswith("| ") and "spread-" in line]
    assert [line.split("|")[2].strip() for line in table] == ["spread-0.01", "spread-0.02", "spread-0.03"]
    assert "P(any hazard)" in report and "P(wall)" in report and "energy [J]" in report
    png = out / "figures" / "routes_map.png"
    assert png.is_file() and png.stat().st_size > 10_000 and "figures/routes_map.png" in report


@pytest.mark.slow
def test_without_scenarios_the_schema_is_kept_and_the_report_has_a_hazard_table(tmp_path):
    from uqmob.report.hazards_section import section_lines
    from uqmob.runner import run_study

    study_run = run_study(uqmob.load_study(study()), tmp_path, report=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    # today's schema (uqmob.summary), nothing of the routes'
    assert {"study", "backend", "seed", "study_sha256", "warnings", "methods"} <= set(summary)
    assert "scenarios" not in summary and "ranking" not in summary
    assert not (tmp_path / "scenarios").exists()
    wall = summary["methods"]["pce"]["hazards"]["wall"]
    low, high = wall["interval_95"]
    assert low <= exact(0.01) <= high
    lines = section_lines(study_run, tmp_path)
    assert lines[0] == "## Hazard probabilities" and (tmp_path / "tables" / "hazards_pce.csv").is_file()
    row = next(line for line in "\n".join(lines).splitlines() if line.startswith("| wall "))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[0] == "wall" and float(cells[1]) == pytest.approx(wall["probability"], rel=1e-3)
    assert cells[3] == wall["estimator"] and int(cells[5]) == wall["surrogate_evaluations"]
    assert float(cells[6]) == pytest.approx(exact(0.01), abs=1e-3)  # the ellipse estimate: exact here
    # the same study with one route, in memory: the Python API returns the routes' run
    routes = uqmob.run(study([{"name": "only", "spread": 0.02}]))
    assert isinstance(routes, RoutesRun) and list(routes.summary["scenarios"]) == ["only"]
    assert routes.ranking[0]["probability"] == pytest.approx(exact(0.02), rel=0.02)


def test_every_route_problem_is_reported_once_with_the_route_name():
    bad = [
        {"name": "wide", "sweep": "sprad", "values": [0.01, 0.02, 0.03]},  # one typo, three routes
        {"name": "slow", "sped": 0.02},
    ]
    with pytest.raises(StudyError) as caught:
        uqmob.load_study(study(bad, order=-1), source="lines.toml")
    problems = caught.value.problems
    typo = [p for p in problems if "sprad" in p]
    assert len(typo) == 1 and typo[0].startswith(
        "lines.toml: scenarios[0] (route 'wide-0.01'): [scenario].sprad"
    )
    assert "did you mean 'spread'" in typo[0]
    assert sum("(route 'slow'): [scenario].sped = 0.02: unknown" in p for p in problems) == 1
    # the study's own problem (a bad order) is every route's too, and is reported once, without a route
    order = [p for p in problems if "order" in p]
    assert len(order) == 1 and "route" not in order[0]
