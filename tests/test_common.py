"""Every registered backend passes the public conformance suite (uqmob.testing)."""

from __future__ import annotations

from uqmob.registry import list_backends, load_backend
from uqmob.testing import BackendCase, parametrize_with_checks

CASES = [BackendCase(load_backend(name)) for name in sorted(list_backends())]


def test_our_backends_are_registered() -> None:
    assert {"ishigami", "numpy-rover", "bullet-rover"} <= set(list_backends())


@parametrize_with_checks(CASES)
def test_conformance(case: BackendCase, check) -> None:
    check(case)
