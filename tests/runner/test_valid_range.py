"""Inputs inside the valid range: the cohesion case of issue 14.

A normal cohesion of 80 +- 60 Pa on Toyoura sand puts P(c < 0) = Phi(-80/60) = 9.12 % of its
probability where the rover cannot run: ``uqmob validate`` refuses it (exit 2) naming the mass and
a distribution with the same mean and std inside the range; with that truncated normal the study
runs and no run fails.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from uqmob.cli import main
from uqmob.runner import run_study
from uqmob.study import parse_study

STUDY = """
[study]
name = "cohesion"
backend = "numpy-rover"
seed = 1

[scenario]
soil = "toyoura-sand"
duration_s = 1.0

[parameters.cohesion]
{definition}

[[methods]]
name = "pce"
kind = "pce"

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 30
"""

NORMAL = "distribution = 'normal'\nmean = 80.0\nstd = 60.0"


def test_validate_refuses_a_normal_cohesion_reaching_below_zero(tmp_path: Path, capsys) -> None:
    path = tmp_path / "cohesion.toml"
    path.write_text(STUDY.format(definition=NORMAL))
    assert main(["validate", str(path)]) == 2
    message = capsys.readouterr().err
    below = stats.norm.cdf(0.0, loc=80.0, scale=60.0)  # 0.0912, the 9.1 %
    assert f"puts {100 * below:.2g} % of its probability below 0" in message
    assert "outside the valid range [0, inf) of numpy-rover's cohesion" in message
    assert 'distribution = "lognormal", mean = 80, std = 60' in message
    # the suggested truncated normal really has the study's mean and std (scipy, not our code)
    pattern = r'"truncated-normal", mean = ([-\d.e]+), std = ([\d.e]+), lower = 0, upper = inf'
    found = re.search(pattern, message)
    assert found, message
    mu, sigma = float(found.group(1)), float(found.group(2))
    suggested = stats.truncnorm(-mu / sigma, math.inf, loc=mu, scale=sigma)
    assert suggested.mean() == pytest.approx(80.0, rel=1e-5)
    assert suggested.std() == pytest.approx(60.0, rel=1e-5)


def test_a_small_mass_outside_is_a_warning(tmp_path: Path, capsys) -> None:
    """P(c < 0) = Phi(-80/25) = 6.9e-4 <= 1e-3: valid, with a warning naming the mass."""
    path = tmp_path / "cohesion.toml"
    path.write_text(STUDY.format(definition=NORMAL.replace("60.0", "25.0")))
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "warning: " in out and "puts 0.069 % of its probability below 0" in out


@pytest.mark.slow
def test_the_suggested_truncated_normal_runs_without_a_failed_run(tmp_path: Path, capsys) -> None:
    path = tmp_path / "cohesion.toml"
    path.write_text(STUDY.format(definition=NORMAL))
    main(["validate", str(path)])
    found = re.search(r'("truncated-normal", mean = [^;]+)', capsys.readouterr().err)
    assert found
    definition = "distribution = " + found.group(1).replace(", ", "\n")
    study = parse_study(STUDY.format(definition=definition), str(path))
    assert study.warnings == ()
    out = run_study(study, tmp_path / "out", report=False)
    assert out.warnings == []
    for run in out.methods.values():
        assert run.failed_runs == 0
        assert np.all(run.design["cohesion"].values >= 0.0)
    # the Monte Carlo sample's cohesion has the mean and std asked for (30 draws: within 4 SE)
    c = out.methods["mc"].design["cohesion"].values
    assert abs(c.mean() - 80.0) < 4 * 60.0 / math.sqrt(c.size)
