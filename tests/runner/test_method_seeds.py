"""Each method draws its own design: independent by default, shared only when asked for."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uqmob.runner import run_study
from uqmob.study import parse_study

STUDY = """
[study]
name = "seeds"
backend = "ishigami"
seed = 11

[parameters.x1]
distribution = "uniform"
lower = -3.0
upper = 3.0

[[methods]]
name = "lhs-a"
kind = "latin-hypercube"
samples = 20

[[methods]]
name = "lhs-b"
kind = "latin-hypercube"
samples = 20

[[methods]]
name = "lhs-c"
kind = "latin-hypercube"
samples = 20
seed = 4

[[methods]]
name = "lhs-d"
kind = "latin-hypercube"
samples = 20
seed = 4
"""


def test_methods_are_independent_unless_given_one_seed(tmp_path: Path) -> None:
    run = run_study(parse_study(STUDY), tmp_path, report=False)
    x = {name: m.design["x1"].values for name, m in run.methods.items()}
    assert not np.allclose(np.sort(x["lhs-a"]), np.sort(x["lhs-b"]))
    np.testing.assert_array_equal(x["lhs-c"], x["lhs-d"])
    assert run.methods["lhs-b"].reused_runs == 0
    assert run.methods["lhs-d"].reused_runs == 20


def test_a_methods_design_does_not_depend_on_the_others(tmp_path: Path) -> None:
    alone = STUDY.split("[[methods]]")[0] + "[[methods]]" + STUDY.split("[[methods]]")[2]
    both = run_study(parse_study(STUDY), tmp_path / "both", report=False)
    only_b = run_study(parse_study(alone), tmp_path / "alone", report=False)
    np.testing.assert_array_equal(only_b.methods["lhs-b"].design["x1"], both.methods["lhs-b"].design["x1"])
