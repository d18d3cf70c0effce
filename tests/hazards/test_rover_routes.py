"""numpy-rover on the paper's slope: hazard probabilities of an order-2 PCE (with its surrogate check)
against a Monte Carlo, and the heading sweep ranked the same way by both (issue 17's must-show).

A ditch lies on the downhill side of the mean path (``y`` below -4.8 cm after 10 s: the rover drifts
downhill by about 5 cm, 5 mm std, on Toyoura sand at 10 deg). Turning the heading toward downhill
(negative) takes the rover along the slope faster with less drift, so the probability of reaching
the ditch falls: about 0.71 at 0 deg and 0.57 at -15 deg (a normal approximation of a 300-run
probe). The Monte Carlo here has 1500 runs per heading and 10 s drives to keep the suite short; the
benchmark (``benchmarks/bench_hazards.py routes``) runs the full 4000-run, 20 s, three-heading sweep.
"""

from __future__ import annotations

import json

import pytest

import uqmob
from uqmob.hazards.routes import rank_routes

pytestmark = pytest.mark.slow

HEADINGS = [-15.0, 0.0]
MC_RUNS = 1500


def sweep_study() -> dict[str, object]:
    return {
        "study": {"name": "rover-heading-sweep", "backend": "numpy-rover", "seed": 11},
        "scenario": {"soil": "toyoura-sand", "slope_deg": 10.0, "duration_s": 10.0, "output_interval_s": 0.5},
        "parameters": {
            "cohesion": {"distribution": "normal", "mean": 80.0, "std": 10.0},
            "friction_angle": {"distribution": "normal", "mean": 38.0, "std": 2.38},
        },
        "methods": [
            {"name": "pce", "kind": "pce", "order": 2},
            {"name": "mc", "kind": "monte-carlo", "samples": MC_RUNS},
        ],
        "analysis": {"outputs": ["x", "y"]},
        "hazards": [
            {"name": "ditch", "kind": "obstacle",
             "vertices": [[-1.0, -0.048], [1.0, -0.048], [1.0, -1.0], [-1.0, -1.0]]},
        ],
        "scenarios": [{"name": "heading", "sweep": "heading_deg", "values": HEADINGS}],
    }  # fmt: skip


def test_pce_with_surrogate_check_agrees_with_monte_carlo_and_ranks_the_headings_alike(tmp_path):
    uqmob.run(sweep_study(), tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    scenarios = summary["scenarios"]
    for name, entry in scenarios.items():
        pce = entry["methods"]["pce"]["hazards"]["ditch"]
        mc = entry["methods"]["mc"]["hazards"]["ditch"]
        low, high = mc["interval_95"]
        assert 0.05 < mc["probability"] < 0.95, (name, mc)  # a probability the comparison can resolve
        assert low <= pce["probability"] <= high, (name, pce, mc)
        assert pce["model_runs"] > 9  # the order-2 design (9 runs) plus the reruns of the surrogate check
    order = {m: [row["scenario"] for row in rank_routes(scenarios, method=m)] for m in ("pce", "mc")}
    assert order["pce"] == order["mc"]
    # and the physics: turning toward downhill lowers the probability of the downhill ditch
    assert order["mc"][0] == "heading--15", order
