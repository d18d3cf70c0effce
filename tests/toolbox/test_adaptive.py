"""Adaptive PCE designs: the LOO target with fewer runs than a fixed budget, the Sobol' extension
a prefix of one sequence, the budget respected, and every point simulated once."""

from __future__ import annotations

import numpy as np
import pytest
from toolbox_cases import ishigami_outputs, ishigami_space

from uqmob.designs import make_design
from uqmob.errors import UserInputError
from uqmob.methods import make_method
from uqmob.pce.adaptive_design import adaptive_pce, worst_loo

SETTINGS = {"fit": "lars", "order": 2, "max_order": 12, "sobol_bootstrap": 0}
TARGET = 1e-3


def test_reaches_the_target_with_fewer_runs_than_the_smallest_fixed_budget_that_does():
    space = ishigami_space()
    out = adaptive_pce(
        space, ishigami_outputs, target_loo=TARGET, max_runs=400, initial_runs=20, batch=10,
        extension="d-optimal", **SETTINGS,
    )  # fmt: skip
    assert out.history.reached and out.history.loo_error[-1] <= TARGET
    n_adaptive = out.history.runs[-1]
    fixed = None
    for budget in (25, 50, 100, 200, 400):  # the budgets one would pick up front, doubling
        method = make_method("pce", space, design="sobol", samples=budget, **SETTINGS)
        design = method.design(seed=0)
        if worst_loo(method.analyze(design, ishigami_outputs(design))) <= TARGET:
            fixed = budget
            break
    assert fixed is not None and n_adaptive < fixed, (n_adaptive, fixed)
    # the history: runs grow by the batch, the last fit is the one returned
    assert out.history.runs == list(range(20, n_adaptive + 1, 10))
    assert out.design.sizes["sample"] == out.outputs.sizes["sample"] == n_adaptive


def test_sobol_extension_is_a_prefix_of_one_sequence_and_the_budget_holds():
    space = ishigami_space()
    calls: list[int] = []

    def simulate(design):
        calls.append(design.sizes["sample"])
        return ishigami_outputs(design)

    out = adaptive_pce(
        space, simulate, target_loo=1e-14, max_runs=45, initial_runs=20, batch=10, seed=3, **SETTINGS
    )
    assert not out.history.reached and out.history.runs == [20, 30, 40, 45]
    assert calls == [20, 10, 10, 5]  # every point simulated once
    fixed = make_design("sobol", space, 45, seed=3)
    for name in space.names:
        np.testing.assert_allclose(out.design[name].values, fixed[name].values, rtol=1e-14)


def test_bad_settings_are_user_errors():
    with pytest.raises(UserInputError, match="extension 'lhs'") as info:
        adaptive_pce(
            ishigami_space(), ishigami_outputs, target_loo=-1, max_runs=5, initial_runs=10, extension="lhs"
        )
    message = str(info.value)
    assert "target_loo = -1" in message and "max_runs = 5" in message
