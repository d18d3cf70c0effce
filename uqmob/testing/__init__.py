"""Public conformance checks for backends, usable from any project's pytest suite.

Examples
--------
In a third party's ``tests/test_my_backend.py``::

    from uqmob.testing import BackendCase, parametrize_with_checks
    from my_package import MyBackend

    @parametrize_with_checks([BackendCase(MyBackend(), scenario={"duration_s": 1.0})])
    def test_conformance(case, check):
        check(case)

Or all at once, raising on the first failure:

>>> from uqmob_analytic.ishigami import Ishigami
>>> check_backend(Ishigami())
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from uqmob.backend import Backend
from uqmob.testing.checks import (
    ALL_CHECKS,
    BackendCase,
    check_batch_equals_one_by_one,
    check_declares_parameters,
    check_deterministic,
    check_finite_at_nominal,
    check_inputs_not_mutated,
    check_output_schema,
    check_output_template,
    check_pickles,
    check_rejects_unknown_parameter,
    check_rejects_unknown_scenario_key,
    check_sample_order_invariant,
    example_inputs,
)

__all__ = [
    "ALL_CHECKS",
    "BackendCase",
    "check_backend",
    "check_batch_equals_one_by_one",
    "check_declares_parameters",
    "check_deterministic",
    "check_finite_at_nominal",
    "check_inputs_not_mutated",
    "check_output_schema",
    "check_output_template",
    "check_pickles",
    "check_rejects_unknown_parameter",
    "check_rejects_unknown_scenario_key",
    "check_sample_order_invariant",
    "example_inputs",
    "parametrize_with_checks",
]


def _as_case(item: Backend | BackendCase) -> BackendCase:
    return item if isinstance(item, BackendCase) else BackendCase(item)


def check_backend(backend: Backend | BackendCase, skip: Iterable[str] = ()) -> None:
    """Run every conformance check; raise :class:`~uqmob.errors.ConformanceError` at the first failure."""
    case = _as_case(backend)
    for check in ALL_CHECKS:
        if check.__name__ not in set(skip):
            check(case)


def parametrize_with_checks(
    backends: Iterable[Backend | BackendCase],
    expected_failures: Mapping[str, str] | None = None,
) -> Callable[[Any], Any]:
    """A pytest decorator: one test per (backend, check), with ids like ``ishigami-check_pickles``.

    The decorated test takes two arguments, ``case`` and ``check``, and calls ``check(case)``.
    ``expected_failures`` maps ``check_name`` (or ``backend_name-check_name``) to the reason a
    check is known to fail; those run as strict xfails, never as silently skipped tests.
    """
    import pytest  # only needed by test suites, not at run time

    known = dict(expected_failures or {})
    cases = [_as_case(b) for b in backends]
    params = []
    for case in cases:
        for check in ALL_CHECKS:
            test_id = f"{case.name}-{check.__name__}"
            reason = known.get(test_id, known.get(check.__name__))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            params.append(pytest.param(case, check, id=test_id, marks=marks))
    return pytest.mark.parametrize(("case", "check"), params)
