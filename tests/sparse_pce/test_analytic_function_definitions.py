"""The exact statistics of uqmob_analytic.functions against Monte Carlo estimates of the same quantities.

Every quantity is checked as the sample mean of independent terms, so its standard error is known:
the mean, the variance (``(y - mu)^2`` with the exact mean), Saltelli's first-order partial
variance ``(f(B) - mu) (f(A_B^i) - f(A))`` and Jansen's total one ``(f(A) - f(A_B^i))^2 / 2``
(``A_B^i`` is ``A`` with input ``i`` taken from ``B``); each must land within 5 standard errors of the
exact value (false alarm probability 6e-7 per check). With 4 x 10^5 samples, the largest index made
5 % too large is detected in every case (checked by perturbing each case's exact values; 3 % is
detected in all but the heavy-tailed lognormal).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from uqmob.parameters import ParameterSpace
from uqmob_analytic import functions

N = 400_000
SIGMAS = 5.0

#: name -> (input mapping, function of physical points (d, n), exact statistics)
CASES: dict[str, tuple[dict, Callable[[np.ndarray], np.ndarray], functions.ExactStatistics]] = {
    "ishigami-default": (
        functions.ishigami_inputs(),
        functions.ishigami,
        functions.ishigami_statistics(),
    ),
    "ishigami-a5-b0.3": (
        functions.ishigami_inputs(),
        lambda x: functions.ishigami(x, a=5.0, b=0.3),
        functions.ishigami_statistics(a=5.0, b=0.3),
    ),
    "g-function-8": (
        functions.g_function_inputs(8),
        lambda x: functions.g_function(x, [0, 1, 4.5, 9, 99, 99, 99, 99]),
        functions.g_function_statistics([0, 1, 4.5, 9, 99, 99, 99, 99]),
    ),
    "g-function-3-small-a": (
        functions.g_function_inputs(3),
        lambda x: functions.g_function(x, [0.0, 0.5, 2.0]),
        functions.g_function_statistics([0.0, 0.5, 2.0]),
    ),
    "exp-linear-5": (
        functions.exp_linear_inputs(5),
        lambda x: functions.exp_linear(x, [0.5, 0.4, 0.3, 0.2, 0.1]),
        functions.exp_linear_statistics([0.5, 0.4, 0.3, 0.2, 0.1]),
    ),
}


def _within(samples: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """``|mean - exact| / standard error`` of the sample mean of each row of ``samples``."""
    estimate = samples.mean(axis=-1)
    error = samples.std(axis=-1, ddof=1) / np.sqrt(samples.shape[-1])
    return np.abs(estimate - exact) / error


@pytest.mark.parametrize("name", list(CASES))
def test_exact_statistics_agree_with_monte_carlo_and_saltelli_estimates(name: str) -> None:
    inputs, model, exact = CASES[name]
    space = ParameterSpace.from_mapping(inputs)
    d = space.dimension
    rng = np.random.default_rng(20240)
    a = space.to_physical(space.from_unit_cube(rng.random((d, N))))
    b = space.to_physical(space.from_unit_cube(rng.random((d, N))))
    f_a, f_b = model(a), model(b)
    assert _within(f_a, exact.mean) < SIGMAS
    assert _within((f_a - exact.mean) ** 2, exact.variance) < SIGMAS
    f_ab = np.empty((d, N))
    for i in range(d):
        mixed = a.copy()
        mixed[i] = b[i]
        f_ab[i] = model(mixed)
    # Saltelli (2010), unbiased for V_i; centring f(B) on the exact mean only lowers its variance.
    first_terms = (f_b - exact.mean) * (f_ab - f_a)
    total_terms = 0.5 * (f_a - f_ab) ** 2  # Jansen (1999), unbiased for V_Ti
    first_sigmas = _within(first_terms, exact.first * exact.variance)
    total_sigmas = _within(total_terms, exact.total * exact.variance)
    assert (first_sigmas < SIGMAS).all(), (first_sigmas, first_terms.mean(axis=1) / exact.variance)
    assert (total_sigmas < SIGMAS).all(), (total_sigmas, total_terms.mean(axis=1) / exact.variance)


def test_the_statistics_are_those_of_the_function_and_of_its_parameters() -> None:
    # Changing a parameter moves the exact values the way the formulas say, not just "some" way.
    base, larger_b = functions.ishigami_statistics(), functions.ishigami_statistics(b=0.2)
    assert larger_b.total[2] > base.total[2] and larger_b.first[1] < base.first[1]
    # g: an input with a_i = 99 is nearly inert; all a_i equal -> all indices equal.
    g = functions.g_function_statistics([1.0, 1.0, 1.0])
    np.testing.assert_allclose(g.first, g.first[0], rtol=1e-15)
    # exp-linear: additive in the exponent, yet a product in y, so total > first for every input.
    e = functions.exp_linear_statistics([0.5, 0.4])
    assert (e.total > e.first).all() and e.first.sum() < 1 < e.total.sum()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: functions.ishigami(np.zeros((2, 4))), "3 inputs on its first axis"),
        (lambda: functions.g_function(np.zeros((2, 4)), [0.0, -1.0]), "> -1"),
        (lambda: functions.exp_linear(np.zeros((3, 4)), [0.1, 0.2]), "2 inputs on its first axis"),
        (lambda: functions.exp_linear_statistics([]), "non-empty 1-d array"),
    ],
)
def test_bad_shapes_and_coefficients_are_named(call: Callable[[], object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()
