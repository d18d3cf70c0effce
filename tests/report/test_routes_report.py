"""``uqmob report DIR`` on the folder of a study with ``[[scenarios]]``: every route's report and
summary, then the top-level ranking and map, rewritten from the stored runs alone.

The backend is a straight drive whose lateral position is ``spread * xi * t`` (``xi ~ N(0, 1)``),
so the probability of crossing the wall ``y > 0.3`` by ``t = T`` is ``Phi(-0.3 / (spread T))``:
the wider route must rank second, and the rewritten ranking must be the one the run wrote.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import uqmob
from uqmob.api import study_toml
from uqmob.backend import OutputInfo, ParameterInfo, ScenarioKey, function_backend
from uqmob.cli import main
from uqmob.registry import unregister_backend

TIMES = np.linspace(0.0, 20.0, 11)
WALL = 0.3


@function_backend(
    "test-routes-report-line",
    [ParameterInfo("xi", "1", 0.0, "lateral spread")],
    {"x": OutputInfo("m", ("time",)), "y": OutputInfo("m", ("time",))},
    scenario_keys=[ScenarioKey("spread", "lateral drift per second per unit xi [m/s]", 0.01)],
    coords={"time": TIMES},
)
def Line(params, scenario):
    """A straight drive whose lateral spread is a scenario key."""
    return {"x": 0.1 * TIMES, "y": scenario["spread"] * params["xi"] * TIMES}


@pytest.fixture
def routes_folder(tmp_path):
    uqmob.register_backend(Line)
    study = {
        "study": {"name": "lines", "backend": Line.name, "seed": 3},
        "scenario": {"spread": 0.01},
        "parameters": {"xi": {"distribution": "normal", "mean": 0.0, "std": 1.0}},
        "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 200}],
        "hazards": [
            {"name": "wall", "kind": "obstacle", "vertices": [[-99, WALL], [99, WALL], [99, 99], [-99, 99]]}
        ],
        "scenarios": [{"name": "spread", "sweep": "spread", "values": [0.03, 0.01]}],
    }
    (tmp_path / "lines.toml").write_text(study_toml(study))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "lines.toml"), "--out", str(out), "--quiet", "--no-report"]) == 0
    yield out
    unregister_backend(Line.name)


@pytest.mark.slow
def test_report_of_a_routes_folder_rewrites_each_route_and_the_ranking(routes_folder, capsys):
    out = routes_folder
    before = json.loads((out / "summary.json").read_text())
    for name in before["scenarios"]:
        assert not (out / "scenarios" / name / "report.md").exists()  # run with --no-report
    (out / "summary.json").write_text(json.dumps({**before, "ranking": []}))  # stale: must be rebuilt
    capsys.readouterr()

    assert main(["report", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"report: {out / 'report.md'}"
    after = json.loads((out / "summary.json").read_text())
    assert after == before  # the ranking recomputed from the stored runs is the run's
    assert [row["scenario"] for row in after["ranking"]] == ["spread-0.01", "spread-0.03"]
    for name in before["scenarios"]:
        route = out / "scenarios" / name
        assert "## Hazard" in (route / "report.md").read_text()
        assert json.loads((route / "summary.json").read_text()) == {
            k: v for k, v in before["scenarios"][name].items() if k not in ("overrides", "out_dir")
        }
    report = (out / "report.md").read_text()
    ranked = [
        line.split("|")[2].strip()
        for line in report.splitlines()
        if line.startswith("| 1") or line.startswith("| 2")
    ]
    assert ranked == ["spread-0.01", "spread-0.03"]
    assert (out / "figures" / "routes_map.png").is_file() and "figures/routes_map.png" in report


def test_a_folder_without_results_is_one_clear_message(tmp_path, capsys):
    (tmp_path / "summary.json").write_text(json.dumps({"study": "s", "scenarios": {"a": {}}}))
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no route has stored results" in err and "Traceback" not in err
